#!/usr/bin/env python3
"""Fails when files of one crate import each other in a cycle.

Cargo forbids cycles between crates but not between the files of one crate; a cycle there
means neither file can be read, tested or moved alone. This checker builds, per crate under
crates/*/src and firmware/*/src, a graph with one node per source file and an edge A -> B when
A uses an item defined in B, then reports every strongly connected component of two or more
files. No dependencies: python3 only.

What counts as A using B:
  - a `use` path, or a qualified path in code (`crate::x::f()`, `super::T`, `ops::conv::lower`
    after `use crate::ops;`), that names an item defined in B. Paths are resolved the way rustc
    does for `crate`, `self`, `super`, `$crate`, child modules and `use` bindings (renames
    included). A path through a re-export (`pub use`) is followed to the file that defines the
    item, so importing `crate::Shape4` depends on shape.rs, not on lib.rs; the re-export itself
    is a use of that file by the re-exporting one.
  - so a child using an item of its parent file (`super::helper`, `use super::*`) counts, and
    so does a parent using an item of its child.
  - a glob import `use m::*` depends on m's file (it takes everything there).
  - a bare `name!` call of a `macro_rules!` defined in another file of the crate (the
    `#[macro_use]` textual scope, which has no path).
  - test modules and `cfg`-gated code count like any other (all cfgs at once).
What does not count:
  - `mod child;` in a parent file (declaring is not using), and a `use` that names only a module
    (`use crate::ops;`): the later `ops::conv::…` paths are what reach a file.
  - comments, doc links and strings; paths to other crates (Cargo already forbids those cycles).
Known limits: a `use` inside a function counts for the whole module; an item the checker cannot
find (made by a macro, or behind a `$name` of one) is taken to be in the file the path reaches.

Known cycles that other work will remove are listed, with why, in
scripts/module-cycles.allow (one cycle a line: the crate, then its files). A cycle passes if it
lies within an allowed one; a new file joining it, or any other cycle, fails the check.

Usage: scripts/check-module-cycles.py [--self-test] [ROOT]
"""

import os
import re
import sys
import tempfile
from collections import defaultdict

TOKEN = re.compile(r"r#[A-Za-z_]\w*|\$?[A-Za-z_]\w*|::|\S")
ITEM_KEYWORDS = {"fn", "struct", "enum", "const", "static", "type", "trait", "union"}


def strip(src):
    """The source with comments, strings and char literals blanked (newlines kept)."""
    out, i, n = [], 0, len(src)
    while i < n:
        c = src[i]
        if src.startswith("//", i):
            j = src.find("\n", i)
            i = n if j < 0 else j
        elif src.startswith("/*", i):
            depth, i = 1, i + 2
            while i < n and depth:
                if src.startswith("/*", i):
                    depth, i = depth + 1, i + 2
                elif src.startswith("*/", i):
                    depth, i = depth - 1, i + 2
                else:
                    out.append("\n" if src[i] == "\n" else "")
                    i += 1
        elif m := re.match(r'b?r(#*)"', src[i:]):
            end = src.find('"' + m.group(1), i + m.end())
            end = n if end < 0 else end + 1 + len(m.group(1))
            out.append('""' + "\n" * src.count("\n", i, end))
            i = end
        elif c == '"' or src.startswith('b"', i):
            j = i + (2 if c == "b" else 1)
            while j < n and src[j] != '"':
                j += 2 if src[j] == "\\" else 1
            out.append('""' + "\n" * src.count("\n", i, j))
            i = j + 1
        elif c == "'":
            # A char literal ('x', '\n', '\u{1F600}') or a lifetime ('a): only the former closes.
            m = re.match(r"'(\\(u\{[0-9a-fA-F]+\}|x[0-9a-fA-F]{2}|.)|[^\\'])'", src[i:])
            out.append("' '" if m else "'")
            i += m.end() if m else 1
        else:
            out.append(c)
            i += 1
    return "".join(out)


def tokens(src):
    """(token, line) pairs of the stripped source."""
    text = strip(src)
    line_starts = [0] + [m.end() for m in re.finditer("\n", text)]
    out, li = [], 0
    for m in TOKEN.finditer(text):
        while li + 1 < len(line_starts) and line_starts[li + 1] <= m.start():
            li += 1
        out.append((m.group(), li + 1))
    return out


class Module:
    def __init__(self, path, file):
        self.path, self.file = path, file
        self.children, self.items, self.bindings, self.globs = set(), set(), {}, []


class Crate:
    def __init__(self, name, src_dir):
        self.name, self.src_dir = name, src_dir
        self.modules = {}  # module path (tuple) -> Module
        self.refs = []  # (file, line, scope, segments, is_glob)
        self.macros = defaultdict(set)  # macro_rules name -> defining files
        self.bare_macros = []  # (file, line, name)
        self.files = []

    def load(self):
        roots = [f for f in ("lib.rs", "main.rs") if os.path.exists(os.path.join(self.src_dir, f))]
        bin_dir = os.path.join(self.src_dir, "bin")
        if os.path.isdir(bin_dir):
            roots += [os.path.join("bin", f) for f in sorted(os.listdir(bin_dir)) if f.endswith(".rs")]
        for i, r in enumerate(roots):
            # Each root is its own crate tree; prefix all but the first so their modules stay apart.
            prefix = () if i == 0 else ("<bin:%s>" % r,)
            self.parse_file(os.path.join(self.src_dir, r), prefix, os.path.dirname(os.path.join(self.src_dir, r)))

    def parse_file(self, file, modpath, child_dir):
        """Parses `file` as module `modpath`; its `mod x;` children live in `child_dir`."""
        rel = os.path.relpath(file, self.src_dir)
        self.files.append(rel)
        with open(file, encoding="utf-8") as f:
            toks = tokens(f.read())
        self.modules.setdefault(modpath, Module(modpath, rel))
        # Brace stack: (module path, its child dir) for inline `mod x {`, None for other blocks.
        stack, scope, sdir = [], modpath, child_dir
        i, n = 0, len(toks)
        while i < n:
            t, line = toks[i]
            nxt = toks[i + 1][0] if i + 1 < n else ""
            if t == "mod" and re.match(r"[A-Za-z_]", nxt) and i + 2 < n:
                name, after = nxt, toks[i + 2][0]
                self.modules[scope].children.add(name)
                if after == ";":
                    self.declare_child(scope, sdir, name, rel, line)
                    i += 3
                    continue
                if after == "{":
                    stack.append((scope, sdir))
                    scope, sdir = scope + (name,), os.path.join(sdir, name)
                    self.modules.setdefault(scope, Module(scope, rel))
                    i += 3
                    continue
            if t == "{":
                stack.append(None)
            elif t == "}" and stack:
                top = stack.pop()
                if top is not None:
                    scope, sdir = top
            elif t == "use" and nxt != "<":
                i = self.parse_use(toks, i + 1, scope, rel)
                continue
            elif t == "macro_rules" and nxt == "!" and i + 2 < n:
                self.macros[toks[i + 2][0]].add(rel)
                self.modules[scope].items.add(toks[i + 2][0])
            elif t in ITEM_KEYWORDS and re.match(r"[A-Za-z_]", nxt):
                self.modules[scope].items.add(nxt)
            elif re.match(r"\$?[A-Za-z_]", t) and (i == 0 or toks[i - 1][0] != "::"):
                j, segs = i, [t]
                while j + 2 < n and toks[j + 1][0] == "::" and re.match(r"\$?[A-Za-z_]", toks[j + 2][0]):
                    segs.append(toks[j + 2][0])
                    j += 2
                # A macro's `$name` is filled in per call: the path is known only up to it.
                cut = next((k for k, x in enumerate(segs) if x.startswith("$") and x != "$crate"), len(segs))
                segs = segs[:cut] if cut else segs[:1]
                if len(segs) > 1:
                    self.refs.append((rel, line, scope, tuple(segs), False))
                elif j + 1 < n and toks[j + 1][0] == "!" and (i == 0 or toks[i - 1][0] not in (".", "macro_rules")):
                    self.bare_macros.append((rel, line, t))
                i = j + 1
                continue
            i += 1

    def declare_child(self, scope, sdir, name, parent_rel, line):
        for cand in (os.path.join(sdir, name + ".rs"), os.path.join(sdir, name, "mod.rs")):
            if os.path.exists(cand):
                child_dir = os.path.dirname(cand) if cand.endswith("mod.rs") else os.path.join(sdir, name)
                self.parse_file(cand, scope + (name,), child_dir)
                return
        print(f"note: {self.name}: {parent_rel}:{line}: no file for `mod {name};`", file=sys.stderr)

    def parse_use(self, toks, i, scope, rel):
        """Parses one `use` tree from toks[i]; records bindings and refs; returns the index after `;`."""
        line = toks[i][1]

        def tree(i, prefix):
            segs = list(prefix)
            if toks[i][0] == "::":
                i += 1
            while True:
                t = toks[i][0]
                if t == "{":
                    i += 1
                    while toks[i][0] != "}":
                        i = tree(i, segs)
                        if toks[i][0] == ",":
                            i += 1
                    return i + 1
                if t == "*":
                    self.modules[scope].globs.append(tuple(segs))
                    self.refs.append((rel, line, scope, tuple(segs), True))
                    return i + 1
                segs.append(t)
                i += 1
                if toks[i][0] == "::":
                    i += 1
                    continue
                alias = segs[-1]
                if toks[i][0] == "as":
                    alias, i = toks[i + 1][0], i + 2
                if segs[-1] == "self":
                    segs.pop()
                    alias = alias if alias != "self" else segs[-1]
                if alias != "_":
                    self.modules[scope].bindings[alias] = tuple(segs)
                self.refs.append((rel, line, scope, tuple(segs), False))
                return i

        i = tree(i, ())
        while i < len(toks) and toks[i][0] != ";":
            i += 1
        return i + 1

    def absolute(self, scope, segs, depth=0):
        """The crate-absolute path of `segs` written in module `scope`, or None (another crate)."""
        first, rest = segs[0], segs[1:]
        if first in ("crate", "$crate"):
            bin_root = scope[:1] if scope and scope[0].startswith("<bin:") else ()
            return bin_root + rest
        if first == "self":
            return scope + rest
        if first == "super":
            up = scope
            while segs and segs[0] == "super":
                up, segs = up[:-1], segs[1:]
            return up + segs
        m = self.modules.get(scope)
        if m is None or depth > 8:
            return None
        if first in m.children:
            return scope + segs
        if first in m.bindings and m.bindings[first] != segs:
            base = self.absolute(scope, m.bindings[first], depth + 1)
            return None if base is None else base + rest
        return None

    def resolve(self, path, depth=0):
        """(module, rest) for an absolute path: the module that defines `rest[0]` (or that `path`
        names, with `rest` empty), following `use` bindings and globs through re-exports."""
        k = len(path)
        while k and path[:k] not in self.modules:
            k -= 1
        m, rest = self.modules[path[:k]], path[k:]
        if not rest or rest[0] in m.items or depth > 8:
            return m.path, rest
        if rest[0] in m.bindings:
            target = self.absolute(m.path, m.bindings[rest[0]])
            return (m.path, rest) if target is None else self.resolve(target + rest[1:], depth + 1)
        for g in m.globs:
            target = self.absolute(m.path, g)
            if target is None:
                continue
            gm, grest = self.resolve(target, depth + 1)
            t = self.modules[gm]
            if not grest and (rest[0] in t.items or rest[0] in t.bindings or rest[0] in t.children or t.globs):
                found = self.resolve(gm + rest, depth + 1)
                if found[1] != rest or found[0] != gm or rest[0] in t.items:
                    return found
        return m.path, rest

    def edges(self):
        """{(from, to): first (line, path text)} over the crate's files."""
        out = {}
        for rel, line, scope, segs, glob in self.refs:
            path = self.absolute(scope, segs)
            if path is None:
                continue
            module, rest = self.resolve(path)
            target = self.modules[module].file
            if (not rest and not glob) or target == rel:
                continue
            out.setdefault((rel, target), (line, "::".join(segs) + ("::*" if glob else "")))
        for rel, line, name in self.bare_macros:
            homes = self.macros.get(name, set())
            if len(homes) == 1 and rel not in homes:
                out.setdefault((rel, next(iter(homes))), (line, name + "!"))
        return out


def cycles(files, edges):
    """Strongly connected components of two or more files (Tarjan), each sorted."""
    graph = defaultdict(list)
    for a, b in edges:
        graph[a].append(b)
    index, low, on, stack, out, counter = {}, {}, set(), [], [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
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
                out.append(sorted(comp))

    sys.setrecursionlimit(10000)
    for f in sorted(files):
        if f not in index:
            visit(f)
    return sorted(out)


def crates(root):
    for group in ("crates", "firmware"):
        base = os.path.join(root, group)
        if not os.path.isdir(base):
            continue
        for name in sorted(os.listdir(base)):
            src = os.path.join(base, name, "src")
            if os.path.isdir(src):
                yield f"{group}/{name}", src


def read_allow(path):
    """{crate: [set of files]} from the allow-list (`#` starts a comment)."""
    allow = defaultdict(list)
    if os.path.exists(path):
        with open(path, encoding="utf-8") as f:
            for line in f:
                words = line.split("#", 1)[0].split()
                if words:
                    allow[words[0]].append(set(words[1:]))
    return allow


def check(root, allow):
    """Prints every cycle; returns how many are not allowed."""
    bad = 0
    for name, src in crates(root):
        crate = Crate(name, src)
        crate.load()
        edges = crate.edges()
        for comp in cycles(crate.files, edges):
            ok = any(set(comp) <= a for a in allow.get(name, []))
            bad += not ok
            print(f"{'allowed' if ok else 'CYCLE'}: {name}: {' '.join(comp)}")
            for (a, b), (line, text) in sorted(edges.items()):
                if a in comp and b in comp:
                    print(f"    {a}:{line} -> {b}  ({text})")
        for a in allow.get(name, []):
            if not any(set(c) & a for c in cycles(crate.files, edges)):
                print(f"note: {name}: allowed cycle {' '.join(sorted(a))} is gone; drop it from the allow-list")
    return bad


SELF_TEST = {
    "src/lib.rs": "pub mod a;\npub mod b;\npub mod c;\npub mod d;\nmod m;\npub use a::Thing;\npub use b::Other;\n#[macro_use]\nmod mac;\n",
    # a -> b through a re-export of b's item; b -> a through a qualified path: a cycle.
    "src/a.rs": "//! uses crate::c::Never in a doc comment (not an edge)\nuse crate::Other;\npub struct Thing;\n",
    "src/b.rs": "pub struct Other;\nfn f() { let _ = crate::a::Thing; let _s = \"crate::d::X\"; }\n",
    # c uses d, d names c only as a module and in a test module's `super::*` (same file): no cycle.
    "src/c.rs": "use crate::d::X;\n",
    "src/d.rs": "use crate::c;\npub struct X;\n#[cfg(test)]\nmod tests { use super::*; }\n",
    # A child using its parent's item does count; the parent declaring the child does not.
    "src/m.rs": "mod k;\npub(crate) fn helper() {}\npub fn g() { k::run(); }\n",
    "src/m/k.rs": "pub fn run() { super::helper(); outln!(); }\n",
    "src/mac.rs": "macro_rules! outln { () => { $crate::b::Other } }\n",
}


def self_test():
    with tempfile.TemporaryDirectory() as root:
        for rel, text in SELF_TEST.items():
            path = os.path.join(root, "crates", "t", rel)
            os.makedirs(os.path.dirname(path), exist_ok=True)
            with open(path, "w", encoding="utf-8") as f:
                f.write(text)
        crate = Crate("crates/t", os.path.join(root, "crates", "t", "src"))
        crate.load()
        got = cycles(crate.files, crate.edges())
        want = [["a.rs", "b.rs"], ["m.rs", "m/k.rs"]]
        assert got == want, f"self-test: cycles {got}, want {want}"
        assert ("m/k.rs", "mac.rs") in crate.edges(), "self-test: bare macro call is an edge"
    print("check-module-cycles self-test: ok")


def main(argv):
    if "--self-test" in argv:
        self_test()
        return 0
    args = [a for a in argv if not a.startswith("--")]
    root = args[0] if args else os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
    allow = read_allow(os.path.join(os.path.dirname(os.path.abspath(__file__)), "module-cycles.allow"))
    bad = check(root, allow)
    if bad:
        print(f"{bad} import cycle(s) between files of a crate; see scripts/check-module-cycles.py")
        return 1
    print("no import cycles outside the allow-list")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
