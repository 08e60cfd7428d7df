"""Code named by an import path (``quadsim.import_path``), as a user's controller or estimator is named on the
command line: each way it can be found, and each way it can fail, said in one line naming the path.

The behaviour pinned is Python's own (``python -m`` finds a module on ``sys.path``, then in the current folder; a
file is a module named after its stem); each module here is written for the test, under a name of its own.
"""

from __future__ import annotations

import sys
import uuid
from types import SimpleNamespace

import pytest

from quadsim.errors import UserError
from quadsim.import_path import import_target, load_entry_point, resolve


@pytest.fixture()
def unique(monkeypatch):
    """A fresh module name, with ``sys.path`` and ``sys.modules`` restored after the test."""
    monkeypatch.setattr(sys, "path", list(sys.path))
    name = f"qs_import_{uuid.uuid4().hex[:8]}"
    yield name
    for key in [k for k in sys.modules if k == name or k.startswith(name + ".")]:
        del sys.modules[key]


def test_a_malformed_path_shows_what_one_looks_like():
    for path in ("nocolon", "module:", ":factory"):
        with pytest.raises(UserError, match=rf"^controller '{path}': an import path is module:factory, e\.g\. x$"):
            resolve(path, "controller", "e.g. x")


def test_a_file_is_a_module_named_after_its_stem_loaded_once_with_dotted_attributes(tmp_path, unique):
    source = tmp_path / f"{unique}.py"
    source.write_text("class Law:\n    class Inner:\n        gain = 3\n")
    path = f"{source}:Law.Inner"
    inner = resolve(path, "controller", "")
    assert inner.gain == 3 and sys.modules[unique].__file__ == str(source)  # pickled by name in a pool's workers
    assert resolve(path, "controller", "") is inner  # the same module: loaded once per process
    with pytest.raises(UserError, match=rf"^controller '{source}:Law.Outer': {source} has no attribute 'Law.Outer'$"):
        resolve(f"{source}:Law.Outer", "controller", "")


def test_a_file_that_is_missing_raises_or_shadows_another_module_is_refused_naming_it(tmp_path, unique):
    missing = tmp_path / "absent.py"
    with pytest.raises(UserError, match=rf"^estimator '{missing}:E': {missing}: no such file$"):
        resolve(f"{missing}:E", "estimator", "")
    broken = tmp_path / f"{unique}.py"
    broken.write_text("1 / 0\n")
    with pytest.raises(UserError, match=rf"^estimator '{broken}:E': importing {broken} raised ZeroDivisionError: "
                                        "division by zero$"):
        resolve(f"{broken}:E", "estimator", "")
    assert unique not in sys.modules  # nothing half-imported left behind
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / f"{unique}.py").write_text("X = 1\n")
    resolve(f"{elsewhere / f'{unique}.py'}:X", "estimator", "")
    broken.write_text("X = 2\n")
    with pytest.raises(UserError, match=rf"^estimator '{broken}:X': a module named '{unique}' is already imported "
                                        rf"from elsewhere \({elsewhere / f'{unique}.py'}\); rename {unique}\.py$"):
        resolve(f"{broken}:X", "estimator", "")


def test_a_module_is_found_on_the_path_or_else_in_the_current_folder(tmp_path, unique, monkeypatch):
    """As ``python -m`` would: the current folder joins the front of ``sys.path`` only when the module is there
    and not found otherwise."""
    (tmp_path / f"{unique}.py").write_text("LAW = 'here'\n")
    monkeypatch.chdir(tmp_path)
    assert str(tmp_path) not in sys.path
    assert resolve(f"{unique}:LAW", "controller", "") == "here" and sys.path[0] == str(tmp_path)
    assert import_target(f"{unique}:LAW", unique, "controller") is sys.modules[unique]


def test_a_module_that_cannot_be_imported_is_refused_saying_where_it_was_looked_for(tmp_path, unique, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(UserError, match=rf"^controller '{unique}:f': cannot import '{unique}' \(ModuleNotFoundError: "
                                        rf"No module named '{unique}'; looked on sys.path and in the current folder "
                                        rf"{tmp_path}\); a file flies as path/to/{unique}\.py:factory$"):
        resolve(f"{unique}:f", "controller", "")
    assert str(tmp_path) not in sys.path  # a folder without the module is not put on the path
    (tmp_path / unique).mkdir()
    (tmp_path / unique / "__init__.py").write_text("")
    with pytest.raises(UserError, match=rf"^controller '{unique}.gone:f': cannot import '{unique}.gone' "
                                        rf"\(ModuleNotFoundError: No module named '{unique}.gone'; looked on sys.path "
                                        rf"and in the current folder {tmp_path}\)$"):
        resolve(f"{unique}.gone:f", "controller", "")  # the package is found, its submodule is not: no hint
    (tmp_path / unique / "bad.py").write_text("raise ValueError('boom')\n")
    with pytest.raises(UserError, match=rf"^controller '{unique}.bad:f': cannot import '{unique}.bad' "
                                        r"\(ValueError: boom\)$"):
        resolve(f"{unique}.bad:f", "controller", "")


def test_a_plugin_is_loaded_with_its_distribution_named_and_a_broken_one_said_in_one_line():
    def broken():
        raise ImportError("its module is gone")

    good = SimpleNamespace(name="mine", value="mine.ctrl:make", dist=SimpleNamespace(name="mine-dist"),
                           load=lambda: "the factory")
    assert load_entry_point(good, "controller") == ("the factory", "plugin mine-dist")
    anonymous = SimpleNamespace(name="mine", value="mine.ctrl:make", load=lambda: "the factory")
    assert load_entry_point(anonymous, "controller") == ("the factory", "plugin")
    bad = SimpleNamespace(name="mine", value="mine.ctrl:make", dist=None, load=broken)
    with pytest.raises(UserError, match=r"^estimator plugin 'mine' \(mine\.ctrl:make\) failed to load: ImportError: "
                                        "its module is gone$"):
        load_entry_point(bad, "estimator")


def test_a_file_in_a_folder_with_a_colon_in_its_name_is_split_at_the_last_colon(tmp_path, unique):
    folder = tmp_path / "run:3"
    folder.mkdir()
    (folder / f"{unique}.py").write_text("GAIN = 7\n")
    assert resolve(f"{folder / f'{unique}.py'}:GAIN", "controller", "") == 7


def test_a_file_named_like_a_built_in_module_is_refused_saying_so(tmp_path):
    """``sys.py`` would be imported as ``sys``, which is built in (no file of its own): refused, naming it."""
    shadow = tmp_path / "sys.py"
    shadow.write_text("X = 1\n")
    with pytest.raises(UserError, match=rf"^controller '{shadow}:X': a module named 'sys' is already imported from "
                                        r"elsewhere \(built in\); rename sys\.py$"):
        resolve(f"{shadow}:X", "controller", "")
