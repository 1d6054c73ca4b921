"""Every public function and method documents all its parameters (numpydoc).

The public API is what the ``__all__`` of each ``hevpg_modes`` module and
subpackage exports.  A parameter counts as documented when it is named in the
docstring's ``Parameters`` (or ``Other Parameters``) section; a combined entry
``soc_from, soc_to : float`` documents both names, and ``*args``/``**kwargs``
may be written with or without their stars.  Class constructors are checked
against the class docstring (numpydoc puts them there), or the ``__init__``
docstring; a dataclass may document its fields as ``Attributes`` instead.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import pkgutil
import warnings

import pytest
from numpydoc.docscrape import NumpyDocString

import hevpg_modes

# Public names whose parameters are not all documented yet.  This list may
# only shrink: once a name is documented the test below fails until the name
# is removed from here.  Do not add names to it; document them instead.
KNOWN_UNDOCUMENTED: set[str] = set()

# Modules that define functions or classes but no __all__ (their public API is
# then unchecked).  Same rule: this list may only shrink.
KNOWN_WITHOUT_ALL: set[str] = set()


def _module_names() -> list[str]:
    names = ["hevpg_modes"]
    for info in pkgutil.walk_packages(hevpg_modes.__path__, "hevpg_modes."):
        parts = info.name.split(".")
        # __main__ runs the CLI on import; private modules are not public API.
        if any(part.startswith("_") for part in parts[1:]):
            continue
        names.append(info.name)
    return sorted(names)


MODULES = _module_names()


def _parsed(doc: str | None) -> NumpyDocString | None:
    if not doc:
        return None
    with warnings.catch_warnings():
        # Unknown section titles are allowed here; this test checks parameters only.
        warnings.simplefilter("ignore")
        return NumpyDocString(inspect.cleandoc(doc))


def _documented_names(doc: NumpyDocString | None, sections=("Parameters", "Other Parameters")) -> set[str]:
    names: set[str] = set()
    if doc is None:
        return names
    for section in sections:
        for parameter in doc[section]:
            for name in parameter.name.split(","):
                names.add(name.strip().lstrip("*"))
    return names


def _parameter_names(function, drop_first: bool) -> list[str]:
    try:
        parameters = list(inspect.signature(function).parameters.values())
    except (TypeError, ValueError):
        return []
    if drop_first and parameters:
        parameters = parameters[1:]
    # A leading underscore marks a private parameter (e.g. a dataclass cache field).
    return [p.name for p in parameters if not p.name.startswith("_")]


def _missing(function, documented: set[str], drop_first: bool) -> list[str]:
    return [name for name in _parameter_names(function, drop_first) if name not in documented]


def _class_problems(cls) -> dict[str, list[str]]:
    problems: dict[str, list[str]] = {}
    qualified = f"{cls.__module__}.{cls.__qualname__}"
    class_doc = _parsed(cls.__doc__)
    for attribute, member in vars(cls).items():
        if attribute == "__init__" and inspect.isfunction(member):
            documented = _documented_names(class_doc) | _documented_names(_parsed(member.__doc__))
            if dataclasses.is_dataclass(cls):
                documented |= _documented_names(class_doc, ("Attributes",))
            missing = _missing(member, documented, drop_first=True)
        elif attribute.startswith("_"):
            continue
        elif isinstance(member, staticmethod):
            missing = _missing(member.__func__, _documented_names(_parsed(member.__func__.__doc__)), drop_first=False)
        elif isinstance(member, classmethod):
            missing = _missing(member.__func__, _documented_names(_parsed(member.__func__.__doc__)), drop_first=True)
        elif inspect.isfunction(member):
            missing = _missing(member, _documented_names(_parsed(member.__doc__)), drop_first=True)
        else:
            continue  # properties, class attributes, enum members
        if missing:
            problems[f"{qualified}.{attribute}"] = missing
    return problems


def _public_objects() -> dict[str, object]:
    """Every public function and class, by its defining module and qualified name."""
    objects: dict[str, object] = {}
    for module_name in MODULES:
        module = importlib.import_module(module_name)
        for name in getattr(module, "__all__", ()):
            obj = getattr(module, name)
            if not (inspect.isfunction(obj) or inspect.isclass(obj)):
                continue
            if not obj.__module__.startswith("hevpg_modes"):
                continue  # a re-exported library object (e.g. from numpy)
            objects[f"{obj.__module__}.{obj.__qualname__}"] = obj
    return objects


def _undocumented() -> dict[str, list[str]]:
    problems: dict[str, list[str]] = {}
    for qualified, obj in _public_objects().items():
        if inspect.isclass(obj):
            problems.update(_class_problems(obj))
        else:
            missing = _missing(obj, _documented_names(_parsed(obj.__doc__)), drop_first=False)
            if missing:
                problems[qualified] = missing
    return problems


def _defines_api(module) -> bool:
    """True when the module defines functions or classes of its own."""
    return any(
        (inspect.isfunction(obj) or inspect.isclass(obj)) and obj.__module__ == module.__name__
        for obj in vars(module).values()
    )


def _modules_without_all() -> set[str]:
    modules = (importlib.import_module(name) for name in MODULES)
    return {m.__name__ for m in modules if not hasattr(m, "__all__") and _defines_api(m)}


@pytest.mark.parametrize("module_name", MODULES)
def test_public_module_imports(module_name):
    module = importlib.import_module(module_name)
    for name in getattr(module, "__all__", ()):
        assert hasattr(module, name), f"{module_name}.__all__ names {name!r}, which it does not define"


def test_modules_declare_all():
    without = _modules_without_all()
    new = sorted(without - KNOWN_WITHOUT_ALL)
    stale = sorted(KNOWN_WITHOUT_ALL - without)
    assert not new, "modules without __all__:\n" + "\n".join(new)
    assert not stale, "these have __all__ now: remove from KNOWN_WITHOUT_ALL:\n" + "\n".join(stale)


def test_public_parameters_are_documented():
    problems = {name: missing for name, missing in _undocumented().items() if name not in KNOWN_UNDOCUMENTED}
    report = "\n".join(f"{name}: {', '.join(missing)}" for name, missing in sorted(problems.items()))
    assert not problems, f"parameters missing from the numpydoc Parameters section:\n{report}"


def test_known_undocumented_list_only_shrinks():
    problems = _undocumented()
    public = set(_public_objects())
    stale = sorted(name for name in KNOWN_UNDOCUMENTED if name not in problems)
    assert not stale, (
        "documented now (or no longer public): remove from KNOWN_UNDOCUMENTED in tests/test_docstrings.py:\n"
        + "\n".join(stale)
    )
    assert public, "no public objects found"


def test_checker_sees_combined_names_and_star_arguments():
    def sample(soc_from, soc_to, *args, scale=1.0, **kwargs):
        """Sample.

        Parameters
        ----------
        soc_from, soc_to : float
            Bounds [-].
        *args : float
            Extra values.
        scale : float
            Factor.
        **kwargs
            Options.
        """

    def incomplete(a, b):
        """Incomplete.

        Parameters
        ----------
        a : int
        """

    assert _missing(sample, _documented_names(_parsed(sample.__doc__)), drop_first=False) == []
    assert _missing(incomplete, _documented_names(_parsed(incomplete.__doc__)), drop_first=False) == ["b"]
    assert _missing(incomplete, _documented_names(_parsed(None)), drop_first=False) == ["a", "b"]
