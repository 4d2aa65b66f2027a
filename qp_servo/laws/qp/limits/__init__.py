"""mink limits of the QP law: one module per limit."""
