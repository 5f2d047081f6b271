"""A plug-in module that raises when imported."""

raise ZeroDivisionError("at import")
