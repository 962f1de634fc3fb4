#!/usr/bin/python3
"""Prints every leaf of a YAML file as PyYAML's safe loader reads it, one per line:
key<TAB>index<TAB>kind<TAB>text   (index '-' for a scalar, 0.. for list items, '#' for an empty list).
Nested maps become dotted keys. The board-file test compares facecap's reading with this."""
import sys

import yaml


def text(v):
    if v is None:
        return "null", ""
    if isinstance(v, bool):
        return "bool", "true" if v else "false"
    if isinstance(v, int):
        return "int", str(v)
    if isinstance(v, float):
        return "float", repr(v)
    s = str(v).replace("\\", "\\\\").replace("\t", "\\t").replace("\n", "\\n")
    return "str", s


def emit(key, v):
    if isinstance(v, dict):
        for k, x in v.items():
            emit(f"{key}.{k}" if key else str(k), x)
    elif isinstance(v, list):
        if not v:
            print(f"{key}\t#\t\t")
        for i, x in enumerate(v):
            print(f"{key}\t{i}\t" + "\t".join(text(x)))
    else:
        print(f"{key}\t-\t" + "\t".join(text(v)))


with open(sys.argv[1], encoding="utf-8-sig") as f:
    src = f.read()
if src.startswith("%YAML:"):  # OpenCV's header is not YAML; facecap skips it too
    src = src[src.index("\n"):]
emit("", yaml.safe_load(src))
