"""Finding a controller plugin by name, like pluginlib: an entry point of the group
`rpr_flex_ros.controllers` (pd and tip are this package's own, in setup.py; a third-party
package registers its plugins the same way in its setup.py or pyproject.toml) or
`module:Class` (a module on the Python path, e.g. a file of your own beside the run).
Every failure is one ControllerError line: no such name, an import that fails, a class
that is not a Plugin."""
from __future__ import annotations

import dataclasses
import importlib
import logging
import traceback
from importlib.metadata import entry_points

from ..errors import ControllerError, RprFlexError
from ..model.params import Manipulator
from ..model.trajectory import Plan
from .plugin import Description, Plugin, gains_of

GROUP = "rpr_flex_ros.controllers"
_log = logging.getLogger(__name__)


def installed() -> list[str]:
    """The names of the plugins registered under GROUP, sorted."""
    return sorted({ep.name for ep in entry_points(group=GROUP)})


def debug_traceback(log, what: str, exc: BaseException) -> None:
    """The traceback of exc at debug level, in the text (rclpy's logger takes no exc_info)."""
    log.debug(f"{what}:\n" + "".join(traceback.format_exception(exc)))


def find(name: str, log=None) -> type[Plugin]:
    """The plugin class named `name`: an entry point of GROUP, or module:Class; a failed
    import's traceback goes to log (default this module's) at debug level."""
    log = log or _log
    if not isinstance(name, str) or not name.strip():
        raise ControllerError(f"controller {name!r}: give an installed name "
                              f"({', '.join(installed()) or 'none installed'}) or module:Class")
    if ":" in name:
        module, _, attr = name.partition(":")
        where = name
        load = lambda: _attribute(importlib.import_module(module), attr)  # noqa: E731
    else:
        found = [ep for ep in entry_points(group=GROUP) if ep.name == name]
        if not found:
            raise ControllerError(f"controller {name!r} is not installed (installed: "
                                  f"{', '.join(installed()) or 'none'}; or give module:Class)")
        where = f"{name} = {found[0].value}"
        load = found[0].load
    try:
        cls = load()
    except Exception as exc:  # a plugin's import may raise anything: one line, traceback at debug
        debug_traceback(log, f"loading controller {where}", exc)
        raise ControllerError(f"controller {where}: import failed "
                              f"({type(exc).__name__}: {exc})") from None
    if not (isinstance(cls, type) and issubclass(cls, Plugin)):
        raise ControllerError(f"controller {where} is not a controller plugin: "
                              f"{cls!r} is not a subclass of {Plugin.__module__}.Plugin")
    return cls


def _attribute(module, path: str):
    obj = module
    for part in path.split("."):
        obj = getattr(obj, part)
    return obj


def configured(m: Manipulator, name: str, gains: dict | None = None, *, rate: float,
               plan: Plan | None = None, log=None) -> Plugin:
    """The plugin `name` configured for m at `rate` Hz along plan (default m's own), with
    gains {name: value} over its Gains' defaults (ParameterError for a bad one)."""
    log = log or _log
    cls = find(name, log)
    values = gains_of(cls, gains)
    description = Description(m, float(rate), plan or Plan(m))
    try:
        plugin = cls()
        plugin.configure(description, values)
    except RprFlexError:  # already one line naming the value (e.g. a ParameterError)
        raise
    except Exception as exc:
        debug_traceback(log, f"configuring controller {name}", exc)
        raise ControllerError(f"controller {name}: configure failed "
                              f"({type(exc).__name__}: {exc})") from None
    return plugin


def gains_record(name: str, gains: dict | None = None) -> dict:
    """Every gain of the plugin `name` (the given ones over its Gains' defaults, validated),
    {name: value}: what a bag's control record and a node's log say the run used."""
    return dataclasses.asdict(gains_of(find(name), gains))
