#!/usr/bin/env python3
"""The architecture rules, checked on the sources (CTest Architecture.*).

  tests/architecture_check.py [SOURCE_DIR] [--graph modules.dot]

- lib/'s modules come in the order lib/CMakeLists.txt adds them, and each one depends only on
  modules before it: both the defrecon_* libraries its CMakeLists.txt links (DEPS and
  TEST_DEPS) and the headers its sources include ("module/x.h", of a module it links directly
  or through another).
- Only objectdb includes <sqlite3.h>.
- No tool source holds more than MAX_TOOL_LINES lines of code (not blank, not comments): a
  tool parses options, calls the library once per item, and writes.
--graph writes the module graph (Graphviz) the checks ran on.
"""
import pathlib
import re
import sys

MAX_TOOL_LINES = 120


def module_order(src):
    text = (src / "lib" / "CMakeLists.txt").read_text()
    order = []
    for m in re.finditer(r"add_subdirectory\((\w+)\)|foreach\(later ([\w ]+)\)", text):
        order += [m.group(1)] if m.group(1) else m.group(2).split()
    return [name for name in order if (src / "lib" / name / "CMakeLists.txt").exists()]


def linked(cmake_text):
    return set(re.findall(r"defrecon_(\w+)", cmake_text.split("defrecon_module(", 1)[-1]))


def included(folder, modules):
    found = {}
    for f in sorted(folder.glob("*")):
        if f.suffix not in (".h", ".cc", ".in"):
            continue
        for line_no, line in enumerate(f.read_text().splitlines(), 1):
            m = re.match(r'\s*#\s*include\s+"(\w+)/', line)
            if m and m.group(1) in modules:
                found.setdefault(m.group(1), f"{f.name}:{line_no}")
    return found


def code_lines(path):
    count, in_comment = 0, False
    for line in path.read_text().splitlines():
        s = line.strip()
        if in_comment:
            in_comment = "*/" not in s
            continue
        if s.startswith("/*"):
            in_comment = "*/" not in s
            continue
        if s and not s.startswith("//"):
            count += 1
    return count


def main(argv):
    graph = None
    if "--graph" in argv:
        i = argv.index("--graph")
        graph = pathlib.Path(argv[i + 1])
        del argv[i : i + 2]
    src = pathlib.Path(argv[1] if len(argv) > 1 else pathlib.Path(__file__).parents[1])
    order = module_order(src)
    rank = {m: i for i, m in enumerate(order)}
    errors, edges, reach = [], [], {}
    print("modules, in order: " + " ".join(order))
    for m in order:
        folder = src / "lib" / m
        deps = linked((folder / "CMakeLists.txt").read_text()) - {m}
        includes = included(folder, rank)
        # What the module may use: what it links, and what those link (in order, so known).
        reach[m] = set(deps).union(*(reach.get(d, set()) for d in deps))
        for d in sorted(deps | set(includes) - {m}):
            edges.append((m, d))
            if d not in rank:
                errors.append(f"lib/{m}: links defrecon_{d}, which is not a module of lib/")
            elif rank[d] > rank[m]:
                where = f"lib/{m}/{includes[d]} includes it" if d in includes else "links it"
                errors.append(f"lib/{m} depends on {d}, a module after it ({where})")
        for d, where in sorted(includes.items()):
            if d != m and d not in reach[m]:
                errors.append(f"lib/{m}/{where}: includes {d}/, which it does not link")
        print(f"  {m:15s} -> {' '.join(sorted(deps)) or '-'}")
    for f in sorted(src.glob("**/*")):
        rel = f.relative_to(src)
        if (f.suffix in (".h", ".cc") and rel.parts[0] in ("lib", "tools", "bench", "fuzz")
                and rel.parts[:2] != ("lib", "objectdb")
                and re.search(r"#\s*include\s*<sqlite3\.h>", f.read_text())):
            errors.append(f"{rel}: includes <sqlite3.h>; only lib/objectdb may")
    tools = {f.name: code_lines(f) for f in sorted((src / "tools").glob("*.cc"))}
    print("tool sources, lines of code: " +
          ", ".join(f"{n} {c}" for n, c in sorted(tools.items(), key=lambda x: -x[1])))
    for name, count in tools.items():
        if count > MAX_TOOL_LINES:
            errors.append(f"tools/{name}: {count} lines of code, more than {MAX_TOOL_LINES}")
    if graph:
        graph.write_text("digraph modules {\n" +
                         "".join(f'  "{a}" -> "{b}";\n' for a, b in edges) + "}\n")
    for e in errors:
        print("architecture_check: error: " + e, file=sys.stderr)
    print(f"architecture_check: {len(order)} modules, {len(edges)} dependencies, "
          f"{len(errors)} error(s)")
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
