"""Scene dict <-> typed :class:`~tpadsl.scene.Scene`: the checks a JSON Schema cannot make
(unique ids, references between parts, finite vectors, positive sizes, usable environment and
render settings) and the exact inverse (``to_json``), key order included."""

from __future__ import annotations

from types import MappingProxyType
from typing import Any, Mapping

from .errors import SceneFormatError
from .scenetypes import (Constraint, Domain, DynamicModel, Environment, Feature, Node, Operand, OperandRef,
                         Provenance, Relabel, RenderSettings, SceneObject, finite, freeze, thaw)


def _bad(source: str, where: str, msg: str) -> SceneFormatError:
    return SceneFormatError(f"{source}: invalid scene at {where}: {msg}")


def _vec3(v: Any, source: str, where: str) -> tuple[float, float, float]:
    if not (isinstance(v, (list, tuple)) and len(v) == 3 and all(finite(x) for x in v)):
        raise _bad(source, where, f"expected three finite numbers, got {v!r}")
    return tuple(v)


# ---- reading -------------------------------------------------------------------------------------


def _node(d: Mapping, seen: dict, source: str) -> Node:
    nid = d["id"]
    if nid in seen:
        raise _bad(source, "tree", f"node id {nid!r} appears twice")
    attrs = None
    if "attributes" in d:
        attrs = freeze({a: {n: Feature(label=f["label"], value=freeze(f["value"])) for n, f in feats.items()}
                        for a, feats in d["attributes"].items()})
    node = Node(id=nid, symbol=d["symbol"], attributes=attrs,
                children=tuple(_node(c, seen, source) for c in d["children"]))
    seen[nid] = node
    return node


def _object(d: Mapping, nodes: dict, source: str) -> SceneObject:
    oid = d["id"]
    where = f"objects/{oid}"
    node = nodes.get(oid)
    if node is None:
        raise _bad(source, where, "the object has no node in the scene tree")
    binds = d["binds"]
    _vec3(binds["position"], source, f"{where}/binds/position")
    if any(s <= 0 for s in _vec3(binds["size"], source, f"{where}/binds/size")):
        raise _bad(source, f"{where}/binds/size", f"sizes must be positive, got {binds['size']}")
    velocity = _vec3(d["velocity"], source, f"{where}/velocity") if "velocity" in d else None
    return SceneObject(id=oid, symbol=d["symbol"], pool=d["pool"], static=d["static"], binds=freeze(binds),
                       bind_labels=freeze(d["bind_labels"]), node=node, velocity=velocity)


def _number(node: Node, key: str, default, source: str, *, positive=False, integer=False):
    v = node.value(key, default) if node is not None else default
    if not finite(v) or (positive and v <= 0) or (integer and v != int(v)):
        what = ("a positive " if positive else "a finite ") + ("whole number" if integer else "number")
        raise _bad(source, f"tree/{node.id}/{key}", f"expected {what}, got {v!r}")
    return int(v) if integer else float(v)


def _environment(node: Node | None, source: str) -> Environment:
    if node is None:
        return Environment(node=None)
    gravity = node.value("ExternalForce.force_value", (0.0, -9.81, 0.0))
    _vec3(gravity, source, f"tree/{node.id}/ExternalForce.force_value")
    for key, default in (("Boundary.boundary", "floor"), ("Boundary.condition", "slip")):
        if not isinstance(node.value(key, default), str):
            raise _bad(source, f"tree/{node.id}/{key}", f"expected a name, got {node.value(key)!r}")
    return Environment(node=node, boundary=node.value("Boundary.boundary", "floor"),
                       condition=node.value("Boundary.condition", "slip"),
                       friction=_number(node, "Boundary.friction", 0.0, source),
                       gravity=tuple(float(g) for g in gravity),
                       fps=_number(node, "Temporal.fps", 24.0, source, positive=True),
                       total_frames=_number(node, "Temporal.total_frames", 48, source, positive=True, integer=True))


def _render(node: Node | None, source: str) -> RenderSettings:
    if node is None:
        return RenderSettings(node=None)
    out = {}
    for key in ("views", "resolution", "samples"):
        v = node.value(f"Output.{key}")
        if v is not None:
            out[key] = _number(node, f"Output.{key}", None, source, positive=True, integer=True)
    engine = node.value("Output.engine")
    if engine is not None and not isinstance(engine, str):
        raise _bad(source, f"tree/{node.id}/Output.engine", f"expected a name, got {engine!r}")
    return RenderSettings(node=node, engine=engine, **out)


def _dynamic(d: Mapping, ids: set, source: str) -> DynamicModel:
    for role, oid in d["roles"].items():
        if oid not in ids:
            raise _bad(source, f"dynamic/roles/{role}", f"no object {oid!r}")
    cons = []
    for k, c in enumerate(d["constraints"]):
        ops = []
        for op in c["operands"]:
            ref = None
            if "ref" in op:
                r = op["ref"]
                if r["object"] not in ids:
                    raise _bad(source, f"dynamic/constraints/{k}", f"operand refers to no object {r['object']!r}")
                ref = OperandRef(role=r["role"], object=r["object"], feature=r["feature"],
                                 component=r.get("component"))
            ops.append(Operand(text=op["text"], fixed=op["fixed"], value=freeze(op["value"]), ref=ref))
        cons.append(Constraint(kind=c["kind"], span=c["span"], params=freeze(c["params"]), operands=tuple(ops)))
    return DynamicModel(model=d["model"], variants=tuple(d["variants"]), relation=d["relation"],
                        roles=freeze(d["roles"]), constraints=tuple(cons))


def _domain(d: Mapping, source: str) -> Domain:
    lo, hi = _vec3(d["min"], source, "domain/min"), _vec3(d["max"], source, "domain/max")
    if any(a >= b for a, b in zip(lo, hi)):
        raise _bad(source, "domain", f"empty: {list(lo)} .. {list(hi)}")
    return Domain(min=lo, max=hi)


def _ref_node(nodes: dict, data: Mapping, key: str, source: str) -> Node | None:
    nid = data[key]
    if nid is not None and nid not in nodes:
        raise _bad(source, key, f"no node {nid!r} in the scene tree")
    return nodes.get(nid) if nid is not None else None


def scene_from_json(cls, data: Mapping, source: str):
    """A ``cls`` (:class:`~tpadsl.scene.Scene`) from a schema-valid scene dict."""
    nodes: dict = {}
    tree = _node(data["tree"], nodes, source)
    objects = tuple(_object(o, nodes, source) for o in data["objects"])
    by_id = {o.id: o for o in objects}
    if len(by_id) != len(objects):
        raise _bad(source, "objects", "object ids are not unique")
    ir = data["ir"]
    prov = Provenance(format_version=data["format_version"], tool_version=data["tool_version"], ir_hash=ir["hash"],
                      ir_source=ir["source"], grammar=ir["grammar"], grammar_version=ir["grammar_version"],
                      seed=data["seed"], index=data["index"], attempts=data["attempts"])
    return cls(provenance=prov, domain=_domain(data["domain"], source), simulator=data["simulator"],
               environment=_environment(_ref_node(nodes, data, "environment", source), source),
               render=_render(_ref_node(nodes, data, "render", source), source),
               objects=objects, dynamic=_dynamic(data["dynamic"], set(by_id), source),
               reassigned=tuple(Relabel(object=r["object"], feature=r["feature"], before=r["from"], after=r["to"])
                                for r in data["reassigned"]),
               tree=tree, _by_id=MappingProxyType(by_id))


# ---- writing -------------------------------------------------------------------------------------


def _node_json(n: Node) -> dict:
    out = {"id": n.id, "symbol": n.symbol}
    if n.attributes is not None:
        out["attributes"] = {a: {k: {"label": f.label, "value": thaw(f.value)} for k, f in feats.items()}
                             for a, feats in n.attributes.items()}
    out["children"] = [_node_json(c) for c in n.children]
    return out


def _object_json(o: SceneObject) -> dict:
    out = {"id": o.id, "symbol": o.symbol, "pool": o.pool, "static": o.static, "binds": thaw(o.binds),
           "bind_labels": thaw(o.bind_labels)}
    if o.velocity is not None:
        out["velocity"] = list(o.velocity)
    return out


def _constraint_json(c: Constraint) -> dict:
    ops = []
    for op in c.operands:
        rec = {"text": op.text, "fixed": op.fixed, "value": thaw(op.value)}
        if op.ref is not None:
            rec["ref"] = {"role": op.ref.role, "object": op.ref.object, "feature": op.ref.feature}
            if op.ref.component is not None:
                rec["ref"]["component"] = op.ref.component
        ops.append(rec)
    return {"kind": c.kind, "span": c.span, "params": thaw(c.params), "operands": ops}


def scene_to_json(scene) -> dict:
    """The dict of a scene file, keys in the order the sampler writes them."""
    p, dm = scene.provenance, scene.dynamic
    return {
        "format": "tpadsl.scene", "format_version": p.format_version, "tool_version": p.tool_version,
        "ir": {"hash": p.ir_hash, "source": p.ir_source, "grammar": p.grammar, "grammar_version": p.grammar_version},
        "seed": p.seed, "index": p.index, "attempts": p.attempts,
        "domain": scene.domain.to_json(),
        "simulator": scene.simulator,
        "environment": scene.environment.node.id if scene.environment.node is not None else None,
        "render": scene.render.node.id if scene.render.node is not None else None,
        "objects": [_object_json(o) for o in scene.objects],
        "dynamic": {"model": dm.model, "variants": list(dm.variants), "relation": dm.relation,
                    "roles": thaw(dm.roles), "constraints": [_constraint_json(c) for c in dm.constraints]},
        "reassigned": [{"object": r.object, "feature": r.feature, "from": r.before, "to": r.after}
                       for r in scene.reassigned],
        "tree": _node_json(scene.tree),
    }
