"""No import circle among the files of a Rust crate (run: python3 tests/import_circles.py lab/src).

Every `crate::a::b`, `super::x` and `self::x` path in a file (in `use` lines and inline) is
resolved to the file of the module it names; so is a path through a child module (`sc::build` in
experiment/mod.rs); a bare `mod x;` declaration is not an edge (a parent declaring a child
is not a use of it). A cycle in the resulting graph is printed and the
exit status is 1. Test modules (`#[cfg(test)] mod tests`) count like any other code.
"""

import pathlib
import re
import sys


def module_of(root, path):
    rel = path.relative_to(root).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] in ("mod", "lib", "main"):
        parts = parts[:-1]
    return tuple(parts)


def file_of(modules, parts, reexports, depth=0):
    """The file of the longest prefix of `parts` that is a module, looking through a
    re-export (`pub use run::Run` in lib.rs) to the module that defines the item."""
    for n in range(len(parts), -1, -1):
        prefix = tuple(parts[:n])
        if prefix in modules:
            item = parts[n] if n < len(parts) else None
            target = reexports.get((prefix, item))
            if target is not None and depth < 8:
                return file_of(modules, list(target) + list(parts[n + 1:]), reexports, depth + 1)
            return modules[prefix]
    return None


def edges(root):
    files = [p for p in root.rglob("*.rs") if "bin" not in p.relative_to(root).parts]
    modules = {module_of(root, p): p for p in files}
    graph = {p: set() for p in files}
    reexports = {}
    for p in files:
        here = module_of(root, p)
        text = re.sub(r"//[^\n]*", "", p.read_text())
        for m in re.finditer(r"\bpub(?:\([a-z]+\))?\s+use\s+([^;]+);", text):
            for target in expand(m.group(1)):
                parts = absolute_path(here, target.split(" as ")[0])
                if parts:
                    name = target.split(" as ")[-1].split("::")[-1]
                    reexports[(here, name)] = parts
    path_re = re.compile(r"\b(crate|super|self)((?:::[A-Za-z_][A-Za-z0-9_]*)+|::\{)")
    for p in files:
        for here, text in scopes(root, p):
            # Expand `use x::{a, b::c}` groups one level.
            for m in re.finditer(r"\buse\s+([^;]+);", text):
                for target in expand(m.group(1)):
                    add(graph, modules, p, here, target, reexports)
            for m in path_re.finditer(text):
                add(graph, modules, p, here, m.group(0).rstrip(":{"), reexports)
            # A path through a child module (`sc::build` in experiment/mod.rs) uses that child.
            for child in re.findall(r"\bmod\s+([a-z_][a-z0-9_]*)\s*;", text):
                if re.search(r"(?<![:\w])" + child + r"::", text):
                    add(graph, modules, p, here, "self::" + child, reexports)
    return graph


def scopes(root, p):
    """(module, text) of a file: its own module, then each inline `mod name {` (the test
    modules), taken to run to the end of the file as they do in this code base."""
    here = module_of(root, p)
    text = re.sub(r"//[^\n]*", "", p.read_text())
    inline = list(re.finditer(r"\bmod\s+([a-z_][a-z0-9_]*)\s*\{", text))
    if not inline:
        return [(here, text)]
    out = [(here, text[: inline[0].start()])]
    for k, m in enumerate(inline):
        end = inline[k + 1].start() if k + 1 < len(inline) else len(text)
        out.append((here + (m.group(1),), text[m.end():end]))
    return out


def expand(use):
    use = re.sub(r"\s+", "", use)
    m = re.match(r"^(.*?)::\{(.*)\}$", use)
    if not m:
        return [use]
    base, inner = m.groups()
    items, depth, cur = [], 0, ""
    for ch in inner:
        if ch == "," and depth == 0:
            items.append(cur)
            cur = ""
            continue
        depth += ch == "{"
        depth -= ch == "}"
        cur += ch
    items.append(cur)
    out = []
    for it in filter(None, items):
        out += expand(base if it == "self" else f"{base}::{it}")
    return out


def absolute_path(here, target):
    """`crate::`/`super::`/`self::` path (or a child-module path) as absolute module parts."""
    parts = target.split("::")
    head, rest = parts[0], parts[1:]
    if head == "crate":
        return rest
    if head == "super":
        base = list(here[:-1])
        while rest and rest[0] == "super":
            base, rest = base[:-1], rest[1:]
        return base + rest
    if head == "self":
        return list(here) + rest
    if head and head[0].islower() and rest and not head.startswith("maizedem") and head not in ("std", "core", "alloc", "serde", "toml", "nalgebra", "heapless", "libm"):
        return list(here) + parts
    return None


def add(graph, modules, p, here, target, reexports=None):
    parts = target.split("::")
    head, rest = parts[0], parts[1:]
    absolute = absolute_path(here, target)
    if absolute is None:
        return
    f = file_of(modules, absolute, reexports or {})
    if f is not None and f != p:
        graph[p].add(f)


def cycles(graph):
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def strong(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(comp)

    sys.setrecursionlimit(10000)
    for v in graph:
        if v not in index:
            strong(v)
    return out


def main(argv):
    root = pathlib.Path(argv[1] if len(argv) > 1 else "lab/src")
    graph = edges(root)
    found = cycles(graph)
    n_edges = sum(len(v) for v in graph.values())
    if found:
        for comp in found:
            print(f"import circle of {len(comp)} files: " + ", ".join(sorted(str(p.relative_to(root)) for p in comp)))
        return 1
    print(f"{root}: {len(graph)} files, {n_edges} imports between them, no circle")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
