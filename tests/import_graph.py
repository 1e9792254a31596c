"""Import circles: one cycle of a module graph, for the layout tests of derivations/ and src/auvpolar/."""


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
