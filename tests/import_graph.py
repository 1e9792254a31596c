"""Import circles: the module graph of a package folder and one cycle of it, for the layout tests of
derivations/ and src/auvpolar/."""
import ast


def _module(path, root):
    rel = path.relative_to(root.parent).with_suffix("")
    parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
    return ".".join(parts)


def _imports(path, root):
    """The modules of root's package `path` imports (relative imports resolved), at the top or in a function."""
    top = root.name
    here = _module(path, root).split(".")
    package = here if path.name == "__init__.py" else here[:-1]
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            base = package[:len(package) - node.level + 1] if node.level else []
            mod = ".".join([*base, *(node.module.split(".") if node.module else [])])
            if mod != top and not mod.startswith(top + "."):
                continue
            if node.module:
                out.add(mod)
            out.update(f"{mod}.{a.name}" for a in node.names)      # `from . import clib` is <top>.clib
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name == top or a.name.startswith(top + "."))
    return out


def module_graph(root):
    """module -> the modules of the same package it imports, for every .py file under the package folder root."""
    files = {_module(p, root): p for p in root.rglob("*.py")}
    return {m: {d for d in _imports(p, root) if d in files and d != m} for m, p in files.items()}


def a_cycle(graph):
    """One import cycle of `graph` (module -> modules it imports) as a list, or None: a depth-first
    search that meets a module still on its path."""
    state = {}

    def visit(m, path):
        state[m] = "open"
        for d in sorted(graph.get(m, ())):
            if d == m or d not in graph:
                continue
            if state.get(d) == "open":
                return path[path.index(d):] + [d]
            if d not in state:
                found = visit(d, path + [d])
                if found:
                    return found
        state[m] = "done"
        return None

    for m in sorted(graph):
        if m not in state:
            found = visit(m, [m])
            if found:
                return found
    return None
