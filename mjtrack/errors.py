"""The one exception that bad user input raises."""


class InputError(ValueError):
    """A scenario, step file or argument that is malformed.

    ``field`` is the dotted path of the offending entry (``targets.cov[1]``), so that the
    message points at what to fix rather than at where the code noticed.
    """

    def __init__(self, field: str, problem: str):
        self.field = field
        self.problem = problem
        super().__init__(f"{field}: {problem}" if field else problem)


class RenderBackendError(RuntimeError):
    """No OpenGL backend could open an offscreen context; the message says what to install."""
