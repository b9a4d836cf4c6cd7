"""Layer 1 of cell.task: a file as a validated, immutable spec, every problem as ``file:line:col: field: what``.

Imports only ``cell.model`` and ``cell.limits``: nothing of the cell's
geometry, the compiler or the plant. See docs/architecture.md for its modules.
"""
