"""The documentation as tests: every docstring example, the README's examples, and the type
stubs (`cpnav.pyi`) against the module's real names and signatures."""

import ast
import doctest
import inspect
from pathlib import Path

import numpy as np
import pytest

import cpnav

HERE = Path(__file__).resolve().parent
STUBS = HERE.parent / "cpnav.pyi"
README = HERE.parent / "README.md"
FLAGS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE


def public():
    return {n: getattr(cpnav, n) for n in dir(cpnav) if not n.startswith("_") and n != "cpnav"}


def docstrings():
    for name, obj in sorted(public().items()):
        yield name, obj.__doc__
        if inspect.isclass(obj):
            for member, value in vars(obj).items():
                if not member.startswith("_") and not isinstance(value, (int, str)):
                    yield f"{name}.{member}", getattr(value, "__doc__", None)


EXAMPLES = [(name, doc) for name, doc in docstrings() if doc and ">>>" in doc]


def test_most_of_the_api_has_examples():
    documented = {name.split(".")[0] for name, _ in EXAMPLES}
    assert len(documented) >= 20, sorted(set(public()) - documented)


@pytest.mark.parametrize("name,doc", EXAMPLES, ids=[n for n, _ in EXAMPLES])
def test_docstring_example(name, doc, datasets, monkeypatch):
    monkeypatch.chdir(datasets.parent)  # the examples' paths are relative to the repository
    test = doctest.DocTestParser().get_doctest(doc, {"cpnav": cpnav, "np": np}, name, None, 0)
    runner = doctest.DocTestRunner(optionflags=FLAGS)
    runner.run(test)
    assert runner.failures == 0, f"{name}: see the doctest output above"


def test_every_public_name_has_a_docstring():
    for name, doc in docstrings():
        assert doc and doc.strip(), name
    assert "InputError" in cpnav.__doc__


def test_readme_examples(datasets, monkeypatch):
    monkeypatch.chdir(datasets.parent)  # the README's paths are relative to the repository
    failures, tried = doctest.testfile(
        str(README), module_relative=False, globs={"cpnav": cpnav, "np": np}, optionflags=FLAGS
    )
    assert tried > 0 and failures == 0


def stub_tree():
    return ast.parse(STUBS.read_text())


def test_stubs_name_exactly_the_public_api():
    declared = {
        node.name
        for node in stub_tree().body
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)) and not node.name.startswith("_")
    }
    assert declared == set(public()) - {"__version__"}


def stub_parameters(node):
    args = node.args
    positional = [a.arg for a in args.posonlyargs + args.args]
    keyword = [a.arg for a in args.kwonlyargs]
    return [p for p in positional if p != "self"], keyword


def runtime_parameters(obj):
    sig = inspect.signature(obj)
    positional = [
        p.name for p in sig.parameters.values()
        if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD) and p.name != "self"
    ]
    keyword = [p.name for p in sig.parameters.values() if p.kind == p.KEYWORD_ONLY]
    return positional, keyword


def test_stub_signatures_match_the_module():
    checked = 0
    for node in stub_tree().body:
        if isinstance(node, ast.FunctionDef):
            assert stub_parameters(node) == runtime_parameters(getattr(cpnav, node.name)), node.name
            checked += 1
        elif isinstance(node, ast.ClassDef) and not node.name.startswith("_"):
            cls = getattr(cpnav, node.name)
            members = {n.name: n for n in node.body if isinstance(n, ast.FunctionDef)}
            attributes = {
                n.target.id for n in node.body
                if isinstance(n, ast.AnnAssign) and isinstance(n.target, ast.Name)
            }
            real = {m for m in vars(cls) if not m.startswith("_")}
            declared = {m for m in members if not m.startswith("_")} | attributes
            assert declared == real, node.name
            for name, fn in members.items():
                target = cls if name == "__init__" else getattr(cls, name)
                if isinstance(inspect.getattr_static(cls, name, None), property) or (
                    name != "__init__" and not callable(target)
                ):
                    continue
                if name == "__init__" and cls.__text_signature__ is None:
                    continue
                try:
                    runtime = runtime_parameters(target)
                except ValueError:  # a getter: no signature
                    continue
                assert stub_parameters(fn) == runtime, f"{node.name}.{name}"
                checked += 1
    assert checked > 30
