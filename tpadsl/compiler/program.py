"""A compiled grammar (:class:`Program`): the IR as JSON data, its content hash and its encoding
(JSON has no infinity: ``±inf`` is written ``"inf"`` / ``"-inf"``)."""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field

from ..errors import SceneFormatError

IR_VERSION = 1


@dataclass(frozen=True, slots=True, kw_only=True)
class Program:
    """A compiled grammar: the IR (JSON data) and its content hash."""

    ir: dict
    hash: str
    sources: dict = field(default_factory=dict, compare=False, repr=False)

    def to_json(self, *, indent: int | None = 1) -> str:
        return json.dumps(encode_ir(self.ir), indent=indent, ensure_ascii=False, allow_nan=False) + "\n"

    @classmethod
    def from_ir(cls, ir: dict) -> "Program":
        if not isinstance(ir, dict) or ir.get("format") != "tpadsl.ir":
            raise SceneFormatError("not a tpadsl IR file")
        if ir.get("ir_version") != IR_VERSION:
            raise SceneFormatError(f"IR version {ir.get('ir_version')} is not supported (this tool reads {IR_VERSION})")
        check_ir_schema(ir)
        ir = decode_ir(ir)
        h = ir_hash(ir)
        if ir.get("hash") != h:
            raise SceneFormatError("IR content hash does not match: the file was edited or is corrupt")
        return cls(ir=ir, hash=h)


_IR_VALIDATOR = None


def check_ir_schema(ir: dict) -> None:
    """Raise :class:`SceneFormatError` when an IR file does not match the shipped schema
    (``tpadsl/schemas/ir.schema.json``): an IR read from a file is input, and its content hash only
    says it is unedited, not that it is well formed."""
    global _IR_VALIDATOR
    if _IR_VALIDATOR is None:
        from importlib import resources
        import jsonschema
        schema = json.loads(resources.files("tpadsl.schemas").joinpath("ir.schema.json").read_text("utf-8"))
        _IR_VALIDATOR = jsonschema.Draft202012Validator(schema)
    try:
        err = next(iter(sorted(_IR_VALIDATOR.iter_errors(ir), key=lambda e: [str(p) for p in e.path])), None)
    except RecursionError:
        raise SceneFormatError("invalid IR: nested too deeply") from None
    if err is not None:
        where = "/".join(str(p) for p in err.path) or "(top level)"
        raise SceneFormatError(f"invalid IR at {where}: {err.message[:300]}")


def encode_nonfinite(v):
    """JSON has no infinity: ±inf is written as the strings "inf" / "-inf"."""
    if isinstance(v, float) and math.isinf(v):
        return "inf" if v > 0 else "-inf"
    if isinstance(v, (list, tuple)):
        return [encode_nonfinite(x) for x in v]
    return v

def decode_nonfinite(v):
    if v == "inf" or v == "-inf":
        return float(v)
    if isinstance(v, list):
        return [decode_nonfinite(x) for x in v]
    return v

def _map_ir(ir: dict, f) -> dict:
    def walk(x):
        if isinstance(x, dict):
            if x.get("k") == "num":
                return {**x, "v": f(x["v"])}
            return {k: walk(v) for k, v in x.items()}
        if isinstance(x, list):
            return [walk(v) for v in x]
        return x
    out = walk(ir)
    if "constants" in out:
        out["constants"] = {k: f(v) for k, v in ir["constants"].items()}
    return out

def encode_ir(ir: dict) -> dict:
    return _map_ir(ir, encode_nonfinite)

def decode_ir(ir: dict) -> dict:
    return _map_ir(ir, decode_nonfinite)

def ir_hash(ir: dict) -> str:
    body = {k: v for k, v in encode_ir(ir).items() if k != "hash"}
    blob = json.dumps(body, sort_keys=True, separators=(",", ":"), ensure_ascii=False, allow_nan=False).encode()
    return "sha256:" + hashlib.sha256(blob).hexdigest()

