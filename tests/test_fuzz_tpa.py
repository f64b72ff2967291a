"""Fuzzing the compiler: whatever the text, ``compile_source`` succeeds or raises a TpaError.

Inputs are random text, soups of the language's own tokens, and small mutations (characters or
tokens deleted, inserted, duplicated or swapped) of the default grammar and of the golden files.
Any other exception is a compiler bug.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tpadsl.compiler import compile_source
from tpadsl.errors import TpaError, TpaErrorGroup

ROOT = Path(__file__).resolve().parent.parent
GOLDEN = ROOT / "tests" / "golden"
TPA_NET = (ROOT / "grammar" / "tpa_net.tpa").read_text(encoding="utf-8")
SOURCES = {p.name: p.read_text(encoding="utf-8") for p in sorted(GOLDEN.glob("*.tpa"))}
SMALL = {**SOURCES, **{p.name: p.read_text(encoding="utf-8") for p in sorted((ROOT / "tests" / "errors").glob("*.tpa"))
                       if p.name.startswith(("infeasible_", "type_"))}}

KEYWORDS = """grammar version import as const domain start production node attribute feature override given
when else bind remove dynamic role let fixed variant relation and lexicon noun adjective adverb preposition
complement verb mesh silent simulators otherwise any all in extend deg inf pi target collision abstract static
environment render real int vec3 dir symbol angle""".split()
PUNCT = "{ } ( ) [ ] , : ; = ~ @ . .. -> ⊕ & ⊙ | + * ? - / +- ± == != ° # //".split() + ['"', "\n"]
FUNCTIONS = """uniform loguniform normal randint choice isotropic cone ring bicone sphere norm normalize dot cross
maxc minc max min abs absv sqrt sin cos vec with_x with_y with_z less_eq less larger_eq larger eq same_dir
oppo_dir similar_dir""".split()
NAMES = ["Scene", "Ball", "Env", "Object", "TargetObj", "sub", "obj", "extra", "position", "size",
         "velocity_value", "velocity_direction", "Motion", "Shape", "x", "y", "z", "C", "p", "JUMP", "from", "to",
         "UP", "DOWN", "tpa_net.tpa", "_lib"]
NUMBERS = ["0", "1", "2", "0.5", "10", "1e3", "1e-300", "1e400", "90", "180", "360", "007", "3.0e8"]
STRINGS = ['"a"', '""', '"box"', '"_lib/objects.tpa"', '"tpa_net.tpa"', '"\\n"', '"\\q"', '"gen:torus"']
TOKENS = KEYWORDS + PUNCT + FUNCTIONS + NAMES + NUMBERS + STRINGS

# TPADSL_FUZZ_EXAMPLES=5000 fuzzes harder (locally); the defaults keep CI on 2 cores fast.
N = int(os.environ.get("TPADSL_FUZZ_EXAMPLES", "250"))
FUZZ = settings(max_examples=N, deadline=None, suppress_health_check=[HealthCheck.too_slow])
FUZZ_LARGE = settings(max_examples=max(1, N // 3), deadline=None, suppress_health_check=[HealthCheck.too_slow])


def check(text: str, *, filename: str = "<fuzz>") -> None:
    """The property: success, or a TpaError whose every part is a TpaError that renders."""
    try:
        compile_source(text, filename=filename, search_path=[GOLDEN])
    except TpaError as e:
        parts = e.errors if isinstance(e, TpaErrorGroup) else [e]
        for part in parts:
            assert isinstance(part, TpaError)
        sources = {filename: text}
        assert e.render(sources)
        str(e)


# ---- random text and token soups ----------------------------------------------------------------
ALPHABET = st.sampled_from(list("abcxyzABC_019 .,:;=~@+-*/?[](){}\"#\n\t\\⊕⊙°±&|!<>$%^'") + ["é", "\x00"])


@FUZZ
@given(st.text(ALPHABET, max_size=200) | st.text(max_size=100))
def test_random_text(text):
    check(text)


@FUZZ
@given(st.lists(st.sampled_from(TOKENS), max_size=60), st.sampled_from([" ", "\n", ""]))
def test_token_soup(tokens, sep):
    check(sep.join(tokens))


@st.composite
def _statement_soup(draw):
    """Sequences that look like declarations, so that the fuzzing gets past the parser more often."""
    head = draw(st.sampled_from([
        "production {n} -> {n}{r} {c}", "node {n} [{t}] {{ {b} }}", "const {n} = {e}", "start {n}",
        "dynamic {n} {{ role {n}: {t} {k}({f}{e}, {n}.{n}) }}", "domain {e} .. {e}",
        "node {n} : {n} {{ attribute {n} {{ feature {n} : {ty} {{ {n} ~ {e} }} }} }}",
        "extend node {n} {{ remove {n}.{n} }}", "override const {n} = {e}", 'import {s} as {n}',
    ]))
    fill = {
        "n": draw(st.sampled_from(NAMES)), "r": draw(st.sampled_from(["", "+", "*", "?"])),
        "c": draw(st.sampled_from(["", "[0..2]", "[2..1]", "[1: 0.5, 2: 0.5]", "[0: 0]", "@0.5", "@2"])),
        "t": draw(st.sampled_from(["target", "collision", "static", "abstract", "any", "bogus"])),
        "b": draw(st.sampled_from(["", "bind size = Shape.size", "remove A.b", "attribute A { }"])),
        "k": draw(st.sampled_from(["less_eq", "eq", "similar_dir", "same_dir", "less", "nope"])),
        "f": draw(st.sampled_from(["", "fixed "])),
        "e": draw(st.sampled_from(["1", "[0, 1, 0]", "uniform(0, 1)", "uniform(1, 0)", "-inf", "1 / 0", "x.y",
                                   "norm([0, 0, 0])", "sqrt(-1)", "[1, 2]", "\"s\"", "1 +- 2", "90 deg",
                                   "loguniform(0, 1)", "cone([0, 0, 0], 10 deg)", "normal(0, 1, 2)", "v[3]"])),
        "ty": draw(st.sampled_from(["real", "int", "vec3", "dir", "symbol", "float"])),
        "s": draw(st.sampled_from(STRINGS)),
    }
    return head.format(**fill)


@FUZZ
@given(st.lists(_statement_soup(), max_size=8))
def test_statement_soup(statements):
    check("\n".join(statements))


# ---- mutations of real grammars -------------------------------------------------------------------
_TOKEN_RE = re.compile(r"\s+|\w+|\"[^\"\n]*\"|->|\.\.|\+-|[=!]=|.", re.S)


@st.composite
def _mutated(draw, sources: dict):
    name = draw(st.sampled_from(sorted(sources)))
    text = sources[name]
    by_token = draw(st.booleans())
    items = _TOKEN_RE.findall(text) if by_token else list(text)
    for _ in range(draw(st.integers(1, 4))):
        if not items:
            break
        i = draw(st.integers(0, len(items) - 1))
        op = draw(st.sampled_from(["delete", "insert", "duplicate", "swap", "replace"]))
        if op == "delete":
            del items[i]
        elif op == "duplicate":
            items.insert(i, items[i])
        elif op == "swap":
            j = draw(st.integers(0, len(items) - 1))
            items[i], items[j] = items[j], items[i]
        else:
            new = draw(st.sampled_from(TOKENS)) if by_token else draw(ALPHABET)
            if by_token:
                new = f" {new} "
            if op == "insert":
                items.insert(i, new)
            else:
                items[i] = new
    return name, "".join(items)


@st.composite
def _renamed(draw, sources: dict):
    """Words replaced by other words of the same file or by edge-case numbers: the text mostly still
    parses, so the semantic passes (names, types, counts, constraints) get the fuzzing."""
    name = draw(st.sampled_from(sorted(sources)))
    items = _TOKEN_RE.findall(sources[name])
    words = [i for i, t in enumerate(items) if re.fullmatch(r"\w+", t)]
    vocabulary = sorted({items[i] for i in words})
    for _ in range(draw(st.integers(1, 3))):
        i = draw(st.sampled_from(words))
        if items[i][0].isdigit():
            items[i] = draw(st.sampled_from(["0", "1", "2", "0.0", "1e9", "1e400", "999999", "3"]))
        else:
            items[i] = draw(st.sampled_from(vocabulary))
    return name, "".join(items)


@FUZZ
@given(_renamed(SMALL))
def test_renamed_golden_and_error_files(case):
    name, text = case
    check(text, filename=name)


@FUZZ_LARGE
@given(_renamed({"tpa_net.tpa": TPA_NET}))
def test_renamed_default_grammar(case):
    name, text = case
    check(text, filename=name)


@FUZZ_LARGE
@given(_mutated({"tpa_net.tpa": TPA_NET}))
def test_mutated_default_grammar(case):
    name, text = case
    check(text, filename=name)


@FUZZ
@given(_mutated(SMALL))
def test_mutated_golden_and_error_files(case):
    name, text = case
    check(text, filename=name)


def test_fuzz_sources_compile():
    """The unmutated golden grammars compile: the mutations start from valid text."""
    compile_source(TPA_NET, filename="tpa_net.tpa")
    for name, text in SOURCES.items():
        compile_source(text, filename=name, search_path=[GOLDEN])
