"""No package imports, even lazily, from a package that imports it back: at every level of sbmb, the
siblings (sub-packages and modules) form no cycle. The layers themselves are import-linter contracts
in pyproject.toml (`lint-imports`, run by .ci/run)."""

import grimp


def sibling_cycles(graph, package):
    """The cycles among the children of `package` (a child stands for everything below it), each as a
    sorted list of child names; then the same inside every child package."""
    children = sorted(graph.find_children(package))

    def child_of(module):
        for child in children:
            if module == child or module.startswith(child + "."):
                return child
        return None

    edges = {child: set() for child in children}
    for child in children:
        for module in {child} | graph.find_descendants(child):
            for imported in graph.find_modules_directly_imported_by(module):
                target = child_of(imported)
                if target is not None and target != child:
                    edges[child].add(target)
    cycles = [sorted(group) for group in _strongly_connected(edges) if len(group) > 1]
    for child in children:
        if graph.find_children(child):
            cycles += sibling_cycles(graph, child)
    return cycles


def _strongly_connected(edges):
    """Tarjan's strongly connected components of {node: set(nodes)}."""
    index, low, stack, on_stack, groups = {}, {}, [], set(), []

    def visit(node):
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for other in edges[node]:
            if other not in index:
                visit(other)
                low[node] = min(low[node], low[other])
            elif other in on_stack:
                low[node] = min(low[node], index[other])
        if low[node] == index[node]:
            group = []
            while True:
                other = stack.pop()
                on_stack.discard(other)
                group.append(other)
                if other == node:
                    break
            groups.append(group)

    for node in sorted(edges):
        if node not in index:
            visit(node)
    return groups


def test_no_package_cycle_at_any_level():
    graph = grimp.build_graph("sbmb")
    assert sibling_cycles(graph, "sbmb") == []


def test_the_cycle_finder_sees_a_cycle():
    assert ([sorted(g) for g in _strongly_connected({"a": {"b"}, "b": {"a"},
                                                     "c": {"a"}}) if len(g) > 1] == [["a", "b"]])
