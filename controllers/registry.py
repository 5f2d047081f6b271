"""Controllers by name: the built-in ones, those that packages register through the entry-point
group ``mjtrack.controllers``, and any class given as ``package.module:Class``."""

import importlib
import os
import sys
from importlib.metadata import entry_points

from mjtrack.errors import ControllerError, InputError

from .base import Controller

ENTRY_POINT_GROUP = "mjtrack.controllers"
BUILTIN = {
    "scp": "mjtrack.controllers.scp:SCPController",
    "scp-exact": "mjtrack.controllers.scp:ExactSCPController",
    "snopt": "mjtrack.controllers.snopt:SnoptController",
    "hold": "mjtrack.controllers.base:HoldController",
}


def _plugins() -> dict[str, str]:
    return {ep.name: ep.value for ep in entry_points(group=ENTRY_POINT_GROUP)}


def names() -> list[str]:
    return sorted({**_plugins(), **BUILTIN})


def _load(target: str, label: str, by_path: bool = False) -> type[Controller]:
    """The class ``target`` (``module:Class``) names. A target given by path (``by_path``)
    is also looked up in the current folder, as ``python -m`` would find a module there;
    the folder comes last on ``sys.path``, so that it never hides an installed package."""
    module_name, _, attribute = target.partition(":")
    if not module_name or not attribute:
        raise InputError("controller", f"{label}: expected package.module:Class")
    if by_path and os.getcwd() not in sys.path:
        sys.path.append(os.getcwd())
    try:
        module = importlib.import_module(module_name)
        cls = getattr(module, attribute, None)
    except KeyboardInterrupt:
        raise
    except BaseException as error:  # noqa: BLE001 - a plug-in's import is untrusted
        raise InputError("controller", f"{label}: cannot import {module_name!r} "
                                       f"({type(error).__name__}: {error})") from None
    if not (isinstance(cls, type) and issubclass(cls, Controller)):
        raise InputError("controller",
                         f"{label}: {target!r} is not a subclass of mjtrack.controllers.Controller")
    return cls


def get(name: str) -> type[Controller]:
    """The controller class registered as ``name``, or loaded from ``module:Class``."""
    if name in BUILTIN:
        return _load(BUILTIN[name], name)
    plugins = _plugins()
    if name in plugins:
        return _load(plugins[name], name)
    if ":" in name:
        return _load(name, name, by_path=True)
    raise InputError("controller", f"unknown controller {name!r}; valid names: "
                                   f"{', '.join(names())}, or package.module:Class")


def build(cls: type[Controller], n_robots: int, n_targets: int, label: str = "",
          **options) -> Controller:
    """``cls(n_robots, n_targets, **options)``; a constructor that raises (any BaseException
    but KeyboardInterrupt: sys.exit, GeneratorExit, a plug-in's own) becomes one
    ControllerError naming the controller."""
    try:
        return cls(n_robots, n_targets, **options)
    except KeyboardInterrupt:
        raise
    except BaseException as error:  # noqa: BLE001 - a plug-in's __init__ is untrusted
        raise ControllerError(f"controller {label or cls.__name__}: building it for N="
                              f"{n_robots}, M={n_targets} failed ({type(error).__name__}: "
                              f"{error})") from None


def create(name: str, n_robots: int, n_targets: int, **options) -> Controller:
    """The controller ``name`` (:func:`get`) built for N robots and M targets (:func:`build`)."""
    return build(get(name), n_robots, n_targets, name, **options)
