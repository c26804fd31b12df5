#!/usr/bin/env python3
"""Decodes the C-encoded softbreak LCM messages in DIR with the generated Python classes and
compares every field with DIR/values.json (written by test_lcm_types); the values must name
every field of each class (its __slots__). Arrays must come back as lists (indexable, reusable).

usage: decode_types.py TYPES_DIR DIR
"""
import json
import math
import os
import struct
import sys

types_dir, folder = sys.argv[1:3]
sys.path.insert(0, types_dir)
import softbreak  # noqa: E402

failures = []


def same(got, want, path):
    if isinstance(want, list):
        if not isinstance(got, (list, tuple)):
            failures.append("%s: a %s, not a list" % (path, type(got).__name__))
            return
        if len(got) != len(want):
            failures.append("%s: %d items, want %d" % (path, len(got), len(want)))
            return
        for i, (g, w) in enumerate(zip(got, want)):
            same(g, w, "%s[%d]" % (path, i))
        return
    if isinstance(want, float) or isinstance(got, float):
        ok = got == want or (math.isfinite(want) and abs(got - want) <= 1e-12 * max(1, abs(want)))
    else:
        ok = got == want
    if not ok:
        failures.append("%s: %r, want %r" % (path, got, want))


values = json.load(open(os.path.join(folder, "values.json")))
for name, want in sorted(values.items()):
    cls = getattr(softbreak, name)
    data = open(os.path.join(folder, name + ".bin"), "rb").read()
    m = cls.decode(data)
    slots = set(cls.__slots__)
    if slots != set(want):
        failures.append("%s: fields %s in Python, %s in the test" %
                        (name, sorted(slots), sorted(want)))
    for field in cls.__slots__:
        if field in want:
            same(getattr(m, field), want[field], name + "." + field)
    # Encoded again in Python: the same bytes.
    if m.encode() != data:
        failures.append("%s: Python encodes other bytes than C" % name)
    print("ok   %s: %d fields" % (name, len(cls.__slots__)), flush=True)

for f in failures:
    print("FAIL " + f)
sys.exit(1 if failures else 0)
