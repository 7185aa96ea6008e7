#!/usr/bin/env python3
"""Render schema/spec.json as the field reference docs/spec-reference.md.
Usage: schema_doc.py schema/spec.json > docs/spec-reference.md (make schema does both)."""
import json, sys


def fmt_num(x):
    return ("%g" % x) if isinstance(x, float) else str(x)


def bounds(p):
    lo = "(%s" % fmt_num(p["exclusiveMinimum"]) if "exclusiveMinimum" in p else \
        ("[%s" % fmt_num(p["minimum"]) if "minimum" in p else None)
    hi = "%s)" % fmt_num(p["exclusiveMaximum"]) if "exclusiveMaximum" in p else \
        ("%s]" % fmt_num(p["maximum"]) if "maximum" in p else None)
    return "%s, %s" % (lo, hi) if lo and hi else ""


def kind(p):
    if "enum" in p:
        return " \\| ".join("`%s`" % e for e in p["enum"])
    t = p.get("type")
    if isinstance(t, list):
        return " or ".join(t)
    if t:
        return t
    if "oneOf" in p:
        return " or ".join(o.get("title", o.get("type", "?")) for o in p["oneOf"])
    return "object"


def default(p, required):
    if required:
        return "**required**"
    if "default" in p:
        return "`%s`" % json.dumps(p["default"])
    return "null" if isinstance(p.get("type"), list) and "null" in p["type"] else "see text"


def table(title, obj, out, seen):
    req = set(obj.get("required", []))
    out.append("\n### %s\n" % title)
    if obj.get("description"):
        out.append(obj["description"] + "\n")
    out.append("| key | type | range | default | meaning |\n| --- | --- | --- | --- | --- |")
    nested = []
    for k, p in obj.get("properties", {}).items():
        if "const" in p:
            out.append("| `%s` | `\"%s\"` | | | selects this variant |" % (k, p["const"]))
            continue
        sub = p
        if "oneOf" in p and any(o.get("type") == "null" for o in p["oneOf"]):
            sub = next(o for o in p["oneOf"] if o.get("type") != "null")
        if sub.get("type") == "object" and "properties" in sub or "oneOf" in sub and "title" in sub:
            nested.append((k, sub))
            out.append("| `%s` | object | | %s | %s (below) |" % (
                k, "**required**" if k in req else ("null" if sub is not p else "{}"),
                sub.get("description", p.get("description", ""))))
            continue
        out.append("| `%s` | %s | %s | %s | %s |" % (k, kind(p), bounds(p), default(p, k in req),
                                                     p.get("description", "")))
    for k, sub in nested:
        name = sub.get("title", k)
        if name in seen:
            continue
        seen.add(name)
        if "oneOf" in sub and "properties" not in sub:
            out.append("\n### %s\n\n%s One of these, chosen by `model`:" % (
                name, sub.get("description", "")))
            for v in sub["oneOf"]:
                table("%s: model \"%s\"" % (name, v["title"]), v, out, seen)
        else:
            table(name, sub, out, seen)


def main():
    schema = json.load(open(sys.argv[1]))
    out = ["# Spec field reference", "",
           "Generated from `schema/spec.json` by `tools/schema_doc.py` (`make schema`); the "
           "schema itself is generated from the decoder's field tables, so this page is what "
           "the decoder accepts. Ranges: `[` inclusive, `(` exclusive. Any object may instead "
           "be `{\"preset\": NAME, ...overrides}` (see `docs/spec.md`)."]
    table("spec", schema, out, set())
    print("\n".join(out))


main()
