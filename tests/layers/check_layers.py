#!/usr/bin/env python3
"""The folders of lib/ in their order, lowest first: a file may include its own folder's headers
and those of folders below it, never above (README: "How the library is laid out"). Prints each
include that breaks the order and exits 1; exits 0 when there is none."""
import os
import re
import sys

ORDER = ["base", "parallel", "mesh", "physics", "contact", "state", "fracture", "query", "core", "capi",
         "render"]
# Folders beside each other in the order: neither may include the other.
BESIDE = [{"query", "core"}, {"capi", "render"}]

root = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "../../lib")
include = re.compile(r'^\s*#\s*include\s*"([A-Za-z0-9_]+)/')
bad = []
folders = sorted(d for d in os.listdir(root) if os.path.isdir(os.path.join(root, d)))
for folder in folders:
    if folder not in ORDER:
        bad.append(f"lib/{folder}/ is not in the order of tests/layers/check_layers.py")
        continue
    for dirpath, _, files in os.walk(os.path.join(root, folder)):
        for name in sorted(files):
            if not name.endswith((".c", ".cc", ".cpp", ".h", ".hpp")):
                continue
            path = os.path.join(dirpath, name)
            with open(path, errors="replace") as f:
                for line_no, line in enumerate(f, 1):
                    m = include.match(line)
                    if not m or m.group(1) not in ORDER or m.group(1) == folder:
                        continue
                    target = m.group(1)
                    above = ORDER.index(target) > ORDER.index(folder)
                    beside = any({folder, target} <= pair for pair in BESIDE)
                    if above or beside:
                        rel = os.path.relpath(path, os.path.join(root, ".."))
                        bad.append(f"{rel}:{line_no}: {folder}/ includes {target}/, which is "
                                   f"{'beside' if beside else 'above'} it")
for b in bad:
    print(b)
print(f"{len(bad)} include(s) against the folder order {' < '.join(ORDER)}")
sys.exit(1 if bad else 0)
