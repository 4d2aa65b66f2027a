"""mink tasks of the QP law: one module per task."""
