"""Every name the docs and docstrings point at exists.

Docstrings cite other parts of the package with Sphinx roles (``:func:`qp_servo.x.f```,
``:mod:`.sibling```); the Markdown docs cite files (``qp_servo/...``, ``benchmarks/...``,
``scenes/...``). A rename that leaves one behind sends a reader nowhere: each is
resolved here.
"""

from __future__ import annotations

import ast
import importlib
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "qp_servo"
ROLE = re.compile(r":(?:mod|func|class|meth|attr|data|exc):`~?([A-Za-z_.][A-Za-z0-9_.]*)`")
FILE = re.compile(r"`((?:qp_servo|benchmarks|scenes|tests|examples|docs)/[A-Za-z0-9_./*-]+)`")


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _resolve(name: str) -> bool:
    """Whether a dotted name is a module, or an attribute chain of one."""
    parts = name.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        module, found = obj, True
        try:
            for attr in parts[cut:]:
                obj = getattr(obj, attr)
        except AttributeError:
            found = _annotated(module, parts[cut:])
        return found
    return False


def _annotated(obj, rest: list[str]) -> bool:
    """A dataclass field or annotated attribute that getattr does not show."""
    for attr in rest[:-1]:
        obj = getattr(obj, attr, None)
        if obj is None:
            return False
    fields = getattr(obj, "__dataclass_fields__", {})
    notes = {}
    for klass in getattr(obj, "__mro__", ()):
        notes.update(getattr(klass, "__annotations__", {}))
    return rest[-1] in fields or rest[-1] in notes


def _docstring_references() -> list[tuple[str, str, str]]:
    """(module, reference, resolved name) of every role in every docstring."""
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        module = _module_name(path)
        package = module if path.name == "__init__.py" else module.rpartition(".")[0]
        tree = ast.parse(path.read_text())
        nodes = [tree] + [
            n for n in ast.walk(tree) if isinstance(n, ast.FunctionDef | ast.ClassDef)
        ]
        owners = {}
        for klass in (n for n in ast.walk(tree) if isinstance(n, ast.ClassDef)):
            owners[id(klass)] = klass.name
            for inner in ast.walk(klass):
                if isinstance(inner, ast.FunctionDef):
                    owners.setdefault(id(inner), klass.name)
        for node in nodes:
            doc = ast.get_docstring(node) or ""
            for ref in ROLE.findall(doc):
                if ref.startswith("qp_servo"):
                    found.append((module, ref, ref))
                elif ref.startswith("."):
                    dots = len(ref) - len(ref.lstrip("."))
                    base = package.split(".")[: len(package.split(".")) - (dots - 1)]
                    found.append((module, ref, ".".join(base) + "." + ref.lstrip(".")))
                elif "." not in ref and ref[:1].isupper():
                    # A bare name: of the class it is documented in, of the module, of a
                    # sibling module (a package's docstring names its modules' classes),
                    # or a builtin.
                    owner = owners.get(id(node))
                    candidates = [f"{module}.{owner}.{ref}"] if owner else []
                    candidates.append(f"{module}.{ref}")
                    folder = path.parent
                    candidates += [
                        f"{_module_name(sibling)}.{ref}" for sibling in sorted(folder.glob("*.py"))
                    ]
                    candidates.append(f"builtins.{ref}")
                    found.append((module, ref, candidates))
    return found


def test_docstring_references_resolve():
    missing = [
        f"{m}: {ref}"
        for m, ref, names in _docstring_references()
        if not any(_resolve(n) for n in ([names] if isinstance(names, str) else names))
    ]
    assert not missing, "docstrings cite names that do not exist:\n" + "\n".join(missing)


@pytest.mark.parametrize(
    "doc", sorted(str(p.relative_to(ROOT)) for p in [ROOT / "README.md", *ROOT.glob("docs/*.md")])
)
def test_files_cited_by_the_docs_exist(doc):
    text = (ROOT / doc).read_text()
    missing = []
    for ref in FILE.findall(text):
        target = ref.rstrip(".,")
        if "*" in target:
            if not list(ROOT.glob(target)):
                missing.append(target)
        elif not (ROOT / target).exists():
            missing.append(target)
    assert not missing, f"{doc} cites files that do not exist: {missing}"
