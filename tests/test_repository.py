"""The house rules a newcomer relies on: the repository stands alone, every unit fits in one's
head, and the packages import one way."""

from __future__ import annotations

import ast
import subprocess
from pathlib import Path

from conftest import ROOT

MAX_LINES = 600  # "no file over about 600 lines" (the project's style)
README_LINES = 200  # README is the entry point; the rest lives in docs/


def tracked(*patterns: str) -> list[Path]:
    out = subprocess.run(["git", "ls-files", *patterns], cwd=ROOT, capture_output=True,
                         text=True, check=True).stdout.split()
    return [ROOT / p for p in out]


# Names of files that live beside a developer's checkout but not in the repository (a physics
# summary and the developers' shared folder); a clone has none of them. Spelled as patterns so
# that this file does not cite them itself.
OUTSIDE = (r"SPE[C]\.md", r"shared/doc[s]", r"\.\./share[d]")


def test_nothing_cites_files_outside_the_repository():
    for pattern in OUTSIDE:
        found = subprocess.run(["git", "grep", "-n", "-E", "--cached", pattern], cwd=ROOT,
                               capture_output=True, text=True, check=False).stdout
        assert found == "", f"{pattern} is cited:\n{found}"


def test_no_source_file_is_over_600_lines():
    long = {str(p.relative_to(ROOT)): n for p in tracked("*.py", "*.C", "*.H", "*.sh")
            if (n := len(p.read_text().splitlines())) > MAX_LINES}
    assert long == {}


MAX_FUNCTION_LINES = 100  # a function reads in one screenful; numba kernels are exempt


def python_functions(path: Path) -> list[tuple[str, int]]:
    """(name, lines) of every function of a Python file not compiled by numba."""
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            if any("jit" in ast.unparse(d) for d in node.decorator_list):
                continue
            out.append((node.name, node.end_lineno - node.lineno + 1))
    return out


def cpp_functions(path: Path) -> list[tuple[int, int]]:
    """(first line, lines) of every function body of a C++ file in the house's layout: a body
    opens with "{" and closes with "}" at the line's start."""
    out, start = [], None
    for k, line in enumerate(path.read_text().splitlines(), 1):
        if line == "{":
            start = k
        elif line == "}" and start is not None:
            out.append((start, k - start + 1))
            start = None
    return out


def test_no_function_is_over_100_lines():
    long = [f"{p.relative_to(ROOT)}: {name} ({n} lines)" for p in tracked("*.py")
            for name, n in python_functions(p) if n > MAX_FUNCTION_LINES]
    long += [f"{p.relative_to(ROOT)}:{first} ({n} lines)" for p in tracked("*.C")
             for first, n in cpp_functions(p) if n > MAX_FUNCTION_LINES]
    assert long == []


def test_the_package_builds_no_path_into_the_benchmarks_or_the_docs():
    # the installed package reads itself, what it is given and its installation (EROSIM_ROOT:
    # workflows/env.sh, the shipped scenes and states, build/): a path into benchmarks/ or docs/
    # is a result or a page it would depend on
    found = []
    for path in tracked("coupler/*.py", "peridynamics/*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Constant) and node.value in ("benchmarks", "docs"):
                found.append(f"{path.relative_to(ROOT)}:{node.lineno} {node.value!r}")
    assert found == []


def test_the_readme_is_an_entry_point():
    assert len((ROOT / "README.md").read_text().splitlines()) <= README_LINES


def imports_of(path: Path, package_root: Path) -> set[str]:
    """The modules a module imports, lazy imports inside functions included (a deferred import
    hides a circle, it does not remove it); imports for type checkers only are left out."""
    module = ".".join(path.relative_to(package_root).with_suffix("").parts)
    if module.endswith(".__init__"):
        module = module[: -len(".__init__")]
        base = module.split(".")
    else:
        base = module.split(".")[:-1]
    tree = ast.parse(path.read_text())
    typing_only = {id(n) for block in ast.walk(tree) if isinstance(block, ast.If)
                   and "TYPE_CHECKING" in ast.unparse(block.test)
                   for n in ast.walk(block)}
    found = set()
    for node in ast.walk(tree):
        if id(node) in typing_only:
            continue
        if isinstance(node, ast.ImportFrom):
            if node.level:
                parts = base[: len(base) - node.level + 1]
                name = ".".join(parts + ([node.module] if node.module else []))
            else:
                name = node.module or ""
            found.add(name)
            found.update(f"{name}.{alias.name}" for alias in node.names)
        elif isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
    return found


def test_no_import_circle_in_coupler_or_peridynamics():
    modules = {}
    for path in tracked("coupler/*.py", "peridynamics/*.py"):
        name = ".".join(path.relative_to(ROOT).with_suffix("").parts)
        modules[name.removesuffix(".__init__")] = path
    graph = {}
    for name, path in modules.items():
        # a package's __init__ re-exporting its modules is not an edge back into them
        targets = {m for m in imports_of(path, ROOT) if m in modules and m != name}
        graph[name] = {t for t in targets if not (name + ".").startswith(t + ".")}
    cycles = []

    def visit(node, stack, done):
        if node in stack:
            cycles.append(stack[stack.index(node):] + [node])
            return
        if node in done:
            return
        done.add(node)
        for nxt in sorted(graph[node]):
            visit(nxt, [*stack, node], done)

    done: set[str] = set()
    for start in sorted(graph):
        visit(start, [], done)
    assert cycles == [], "import circles: " + "; ".join(" -> ".join(c) for c in cycles)


def test_peridynamics_imports_nothing_from_coupler():
    for path in tracked("peridynamics/*.py"):
        assert not any(m.split(".")[0] == "coupler" for m in imports_of(path, ROOT)), path
