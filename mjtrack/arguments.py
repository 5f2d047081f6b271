"""The command line's argument parsers read a value that looks like a negative or infinite
number (``-1``, ``-2e-3``, ``-inf``, ``-nan``) as a value, so that the option's own check
names what is wrong with it; argparse alone takes ``-inf`` or ``-1e-3`` for an option and says
only "expected one argument"."""

import argparse
import re

NUMBER = re.compile(r"^-(?:(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|inf|infinity|nan)$", re.I)


class NumbersAsValues(argparse.ArgumentParser):
    """An ArgumentParser whose words matching :data:`NUMBER` are values, never options."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        # argparse decides "a negative number, so a value" by this pattern alone
        self._negative_number_matcher = NUMBER


def robot_risk(text: str) -> float | str:
    """The value of ``--robot-risk``: ρ3, the per-robot bound of MODEL.md §12 (its sign and
    size checked where the scenario takes it), or ``off``, which turns a scenario's bound
    off."""
    if text == "off":
        return text
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"must be a positive number or 'off', got {text!r}") from None
