"""The code's layout: no import cycles, and PPO that knows nothing of mirrorlab's extensions."""
import ast
import re

from conftest import ROOT

PACKAGE = ROOT / "mirrorlab"


def _imports() -> dict[str, set[str]]:
    """module -> the mirrorlab modules it imports, at the top or inside functions alike."""
    modules = {}
    for path in PACKAGE.rglob("*.py"):
        name = ".".join(path.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")
        modules[name] = path
    graph = {}
    for name, path in modules.items():
        found = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("mirrorlab"):
                for alias in node.names:
                    full = f"{node.module}.{alias.name}"
                    found.add(full if full in modules else node.module)
            elif isinstance(node, ast.Import):
                found.update(a.name for a in node.names if a.name.startswith("mirrorlab"))
        # a package's __init__ is imported by its modules implicitly: only edges between real modules count
        graph[name] = {m for m in found if m in modules and m != name and m != "mirrorlab"
                       and not name.startswith(m + ".")}
    return graph


def _cycle(graph: dict[str, set[str]]) -> list[str]:
    """One import cycle, as the modules along it, or [] (depth-first search)."""
    state, stack = {}, []

    def visit(v):
        state[v] = "open"
        stack.append(v)
        for w in sorted(graph[v]):
            if state.get(w) == "open":
                return stack[stack.index(w):] + [w]
            if w not in state and (found := visit(w)):
                return found
        state[v] = "done"
        stack.pop()
        return []

    for v in sorted(graph):
        if v not in state and (found := visit(v)):
            return found
    return []


def test_no_module_imports_itself_in_a_circle():
    cycle = _cycle(_imports())
    assert not cycle, f"import cycle: {' -> '.join(cycle)}"


def test_the_cycle_finder_finds_a_cycle():
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set()}) == []


def test_ppo_knows_nothing_of_the_extensions():
    source = (PACKAGE / "learning" / "ppo.py").read_text()
    code = re.sub(r'""".*?"""', "", source, flags=re.S)  # the docstrings may name them, the code may not
    for word in ("teacher", "aux", "zero_at_target", "at_target", "graft", "init_pixels", "init_policy",
                 "retry_missed", "episode_frames", "best_by", "test_every", "vector"):
        assert word not in code, f"ppo.py's code mentions {word!r}: it belongs in its extension's module"
    assert not (_imports()["mirrorlab.learning.ppo"] - {"mirrorlab.core.errors"}), "ppo.py imports mirrorlab modules"


def _imports_inside_functions(path) -> list[int]:
    """The lines of the mirrorlab imports inside a function of ``path``."""
    lines = []
    for fn in ast.walk(ast.parse(path.read_text())):
        if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
            for node in ast.walk(fn):
                if (isinstance(node, ast.ImportFrom) and (node.module or "").startswith("mirrorlab")) or (
                        isinstance(node, ast.Import) and any(a.name.startswith("mirrorlab") for a in node.names)):
                    lines.append(node.lineno)
    return sorted(set(lines))


def test_modules_are_short_and_import_mirrorlab_at_their_top():
    """One concept a module: none over 500 lines, the command line's entry point under 150; the arrows between
    modules visible at their tops (an import inside a function only for an optional heavy dependency)."""
    long = {p.relative_to(ROOT).as_posix(): n for p in PACKAGE.rglob("*.py")
            if (n := len(p.read_text().splitlines())) > 500}
    assert long == {}, f"modules over 500 lines: {long}"
    assert len((PACKAGE / "__main__.py").read_text().splitlines()) < 150
    inside = {p.relative_to(ROOT).as_posix(): lines for p in PACKAGE.rglob("*.py")
              if (lines := _imports_inside_functions(p))}
    assert sum(map(len, inside.values())) <= 10, f"mirrorlab imports inside functions: {inside}"


def test_an_import_inside_a_function_is_found(tmp_path):
    (tmp_path / "m.py").write_text("import os\n\ndef f():\n    from mirrorlab.core import paths\n    return paths\n")
    assert _imports_inside_functions(tmp_path / "m.py") == [4]
