"""Layer 3 of cell.task: a job with every reference checked, compiled into ordered throw goals.

Imports the two layers below and ``cell.plan`` (the ẏ-window query and the planner). See docs/architecture.md.
"""
