"""Stable tags for the state classes a checkpoint stores, so the code can move without breaking
old files.

A checkpoint names the class of its state (``state_class`` in the run file) by a tag from
``TAGS``, never by a module path. ``class_of`` reads a tag, or one of the ``module:qualname``
names that files written before the tags stored (``LEGACY``), which keep resuming whatever
module the class lives in now. A tag is added here when a state class is added; a tag is never
renamed or reused.
"""

from __future__ import annotations

import dataclasses
import importlib

from coarsen.errors import CoarsenError

TAGS = {
    "mode": ("coarsen.engine.state", "ModeState"),     # a fixed grid's state
    "band": ("coarsen.remesh.state", "BandState"),     # a remeshed band with its out-band
}
"""Tag -> (module, class) of every state a checkpoint can hold."""

LEGACY = {
    "coarsen.stepper:ModeState": "mode",
    "coarsen.remesh:BandState": "band",
    "coarsen.remesh.state:BandState": "band",
}
"""The ``module:qualname`` names run files stored before the tags, and the tag each means."""


def tag_of(cls: type) -> str:
    """The tag of a state class (``CoarsenError`` for a class that has none)."""
    for tag, (module, name) in TAGS.items():
        if cls.__name__ == name and cls.__module__ == module:
            return tag
    raise CoarsenError(f"{cls.__module__}.{cls.__qualname__} has no state tag "
                       "(coarsen.io.tags.TAGS): it cannot be checkpointed")


def class_of(name: str) -> type:
    """The state class a checkpoint names: a tag, or a legacy ``module:qualname``; anything
    else is a ``CoarsenError`` that names it."""
    from coarsen.engine.state import ModeState

    tag = LEGACY.get(name, name)
    if tag not in TAGS:
        raise CoarsenError(f"checkpoint state_class = {name!r} is not a coarsen state "
                           f"(known: {', '.join(sorted(TAGS))})")
    module, cls_name = TAGS[tag]
    cls = getattr(importlib.import_module(module), cls_name)
    if not (isinstance(cls, type) and issubclass(cls, ModeState) and dataclasses.is_dataclass(cls)):
        raise CoarsenError(f"checkpoint state_class = {name!r} is not a state (a ModeState)")
    return cls
