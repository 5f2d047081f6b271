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


class DivergenceError(RuntimeError):
    """A run went numerically wrong: ``quantity`` stopped being finite at control step
    ``step``. ``log`` holds the steps before it, when the run kept them."""

    def __init__(self, step: int, quantity: str):
        self.step = step
        self.quantity = quantity
        self.log = None
        super().__init__(f"the run diverged at step {step}: {quantity} is not finite")
