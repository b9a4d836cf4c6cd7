"""Layer 2 of cell.task: the cell in the throwing plane, and the layout's geometric rules. Reads no file itself.

Imports only :mod:`cell.task.files` and ``cell.model``. See docs/architecture.md for its modules.
"""
