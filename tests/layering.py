#!/usr/bin/env python3
"""layering.py LAYERS_TXT SRC_TOONKIT_DIR: checks that src/toonkit/'s folders are layers.

LAYERS_TXT is what src/toonkit/CMakeLists.txt declares ("folder: deps..."), the same list
its target_link_libraries are made from. Fails, naming file and line, when
  - a folder under src/toonkit/ is not a declared layer,
  - the declared layers depend on each other in a cycle,
  - a source includes "toonkit/<folder>/..." of a folder its own layer does not depend on
    (directly or through the layers it uses): an upward or sideways include.
"""
import os
import re
import sys


def read_layers(path):
    layers = {}
    with open(path) as f:
        for n, line in enumerate(f, 1):
            line = line.strip()
            if not line or line.startswith("#"):
                continue
            name, _, deps = line.partition(":")
            layers[name.strip()] = deps.split()
    return layers


def find_cycle(layers):
    state = {}  # 1: on the stack, 2: done

    def visit(node, stack):
        state[node] = 1
        for d in layers.get(node, []):
            if state.get(d) == 1:
                return stack[stack.index(d):] + [d] if d in stack else [node, d]
            if d not in state:
                c = visit(d, stack + [d])
                if c:
                    return c
        state[node] = 2
        return None

    for node in layers:
        if node not in state:
            c = visit(node, [node])
            if c:
                return c
    return None


def closure(layers, name):
    seen, todo = set(), list(layers.get(name, []))
    while todo:
        d = todo.pop()
        if d not in seen:
            seen.add(d)
            todo.extend(layers.get(d, []))
    return seen


def main():
    layers_txt, src = sys.argv[1], sys.argv[2]
    layers = read_layers(layers_txt)
    errors = []
    for d in layers.values():
        for dep in d:
            if dep not in layers:
                errors.append(f"{layers_txt}: '{dep}' is used but is not a layer")
    cycle = find_cycle(layers)
    if cycle:
        errors.append(f"{layers_txt}: the layers depend on each other in a cycle: {' -> '.join(cycle)}")
    include = re.compile(r'^\s*#\s*include\s*"toonkit/([^/"]+)/')
    for folder in sorted(os.listdir(src)):
        path = os.path.join(src, folder)
        if not os.path.isdir(path):
            continue
        if folder not in layers:
            errors.append(f"{path}: a folder of src/toonkit that is not a layer in src/toonkit/CMakeLists.txt")
            continue
        allowed = closure(layers, folder) | {folder}
        for root, _, files in os.walk(path):
            for name in sorted(files):
                if not name.endswith((".h", ".cpp", ".inl")):
                    continue
                file = os.path.join(root, name)
                with open(file, encoding="utf-8") as f:
                    for n, line in enumerate(f, 1):
                        m = include.match(line)
                        if m and m.group(1) not in allowed:
                            errors.append(f"{file}:{n}: {folder}/ includes toonkit/{m.group(1)}/, which the "
                                          f"{folder} layer does not depend on (it may use: "
                                          f"{', '.join(sorted(allowed - {folder})) or 'nothing'})")
    for e in errors:
        print(e)
    if errors:
        print(f"FAILURE: {len(errors)} layering error(s)")
        return 1
    print(f"PASS: {len(layers)} layers, no cycle, every include goes downwards")
    return 0


if __name__ == "__main__":
    sys.exit(main())
