"""Builds tests/data/synonym_substitutions.jsonl: every WordNet 3.0 lemma of every sense of every
word of the default grammar's lexicon (nouns, adjectives, adverbs, verbs), substituted in
template captions of the default grammar (300 scenes, seed 0) where that word is said, with a
judgement read from the substituted sentence. Rows with ``"offered": true`` are the lemmas of the
synset a sense-based synonym step takes for the word (the previous rule: the most frequent sense
in the preferred lexicographer files, and the current one: the lexicon's named sense or its
default), each in three different captions; the lemmas of all other senses once. Judgement: "good" when a native speaker would say the new
sentence describes the same scene, "bad" otherwise (wrong sense, wrong register, another label's
word, a phrase that changes the construction). The judgements are the tables below, written by
reading the listed sentences; run this script again only to regenerate the contexts.

    .venv/bin/python tests/data/make_synonym_set.py
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

# judged good (replacement -> original word); everything else listed by WordNet is judged bad
GOOD = {
    "ball": {"orb"},
    "globe": {"ball", "orb"},
    "torus": {"toroid"},
    "small": {"little"},
    "medium-sized": {"medium-size", "moderate-sized", "moderate-size"},
    "large": {"big"},
    "huge": {"immense"},
    "heavy": {"dense", "weighty"},
    "glossy": {"shiny", "glistening", "lustrous"},
    "shiny": {"glossy", "glistening", "lustrous", "burnished"},
    "matte": {"matt"},
    "rough": {"bumpy"},
    "red": {"reddish", "blood-red", "carmine", "cherry-red", "crimson", "ruby-red", "scarlet"},
    "blue": {"bluish", "blueish"},
    "green": {"greenish"},
    "orange": {"orangish"},
    "yellow": {"yellowish"},
    "pink": {"pinkish"},
    "purple": {"violet", "purplish"},
    "brown": {"brownish", "chocolate-brown"},
    "black": {"pitch-black"},
    "gray": {"grey", "greyish", "grayish"},
    "elastic": {"flexible", "pliable", "pliant"},
    "rigid": {"stiff", "inflexible", "unbending"},
    "liquid": {"fluid"},
    "granular": {"grainy", "gritty", "coarse-grained"},
    "quickly": {"rapidly", "speedily"},
    "upwards": {"upward", "up"},          # "up" is bad after "thrown" (CONTEXT below)
    "downwards": {"downward", "down"},
    "forwards": {"forward"},
    "backwards": {"backward", "rearward", "rearwards"},
    "jump": {"leap", "bound", "spring"},
    "fall": {"descend"},
    "throw": {"hurl"},
    "slide": {"skid"},
    "strike": {"hit"},
    "hit": {"strike"},
}
# judgements that depend on the sentence: (original, replacement, verb lemma of the sentence) -> label
CONTEXT = {("upwards", "up", "throw"): "bad"}
POS = {"noun": "n", "adjective": "a", "adverb": "r", "direction": "r", "verb": "v"}


def main() -> int:
    from nltk.corpus import wordnet as wn
    from tpadsl.captions import CaptionConfig, Captioner, caption_rng
    from tpadsl.compiler import compile_file
    from tpadsl.sampler import Sampler

    prog = compile_file(ROOT / "grammar" / "tpa_net.tpa")
    sampler = Sampler(prog)
    cap = Captioner(prog.ir, config=CaptionConfig(n=8, synonyms=False, filter=False))
    contexts: dict = {}                 # (word, pos) -> [(template, piece index)]
    for i in range(300):
        scene = sampler.sample(seed=0, index=i)
        for t, text, _ in cap.templates(scene, rng=caption_rng(scene).spawn(2)[0]):
            for k, p in enumerate(t.pieces):
                if p.lemma and p.pos:
                    contexts.setdefault((p.lemma, p.pos), []).append((t, k))
    from tpadsl.captions.model import Lexicon
    from tpadsl.captions.synonyms import shared_wordnet
    senses = Lexicon(prog.ir).senses
    rows, seen = [], set()
    for (word, pos), ctx in sorted(contexts.items()):
        offered = {s.name() for s in (old_sense(wn, word, pos), shared_wordnet().sense(word, pos, senses.get(word)))
                   if s is not None}
        n = 0
        for s in wn.synsets(word.replace(" ", "_"), pos):
            for lem in s.lemmas():
                rep = lem.name().replace("_", " ")
                if rep.lower() == word or (word, pos, rep) in seen:
                    continue
                seen.add((word, pos, rep))
                for _ in range(3 if s.name() in offered else 1):
                    t, k = ctx[n % len(ctx)]
                    n += 1
                    rows.append(row(t, k, word, pos, rep, s.name(), s.name() in offered))
    out = Path(__file__).with_name("synonym_substitutions.jsonl")
    out.write_text("".join(json.dumps(r, ensure_ascii=False) + "\n" for r in rows))
    for name, rs in (("offered", [r for r in rows if r["offered"]]), ("all", rows)):
        good = sum(r["label"] == "good" for r in rs)
        print(f"{out.name} ({name}): {len(rs)} substitutions, {good} good, {len(rs) - good} bad")
    return 0


def old_sense(wn, word, pos):
    """The intended synset by the previous rule (before lexicon senses)."""
    pref = {"n": ("noun.shape", "noun.artifact", "noun.object", "noun.substance"),
            "v": ("verb.motion", "verb.contact")}.get(pos)
    syns = wn.synsets(word.replace(" ", "_"), pos)
    chosen = next((s for s in syns if s.lexname() in pref), None) if pref else None
    return chosen if chosen is not None else (syns[0] if syns else None)


def row(t, k, word, pos, rep, synset, offered):
    from tpadsl.captions.surface import inflect_word, render
    pieces = [q.copy() for q in t.pieces]
    for q in pieces:          # the word everywhere it names the same thing ("a ball ... the ball")
        if q.lemma == word and q.pos == pos and q.ref == t.pieces[k].ref:
            q.text = inflect_word(rep, q.form) if q.form else rep
    template, _ = render(t.pieces)
    para, _ = render(pieces)
    verb = next((q.lemma for q in t.pieces if q.kind == "verb"), None)
    label = CONTEXT.get((word, rep, verb)) or ("good" if rep in GOOD.get(word, ()) else "bad")
    return {"original": word, "pos": pos, "replacement": rep, "synset": synset, "offered": offered,
            "template": template, "paraphrase": para, "label": label}


if __name__ == "__main__":
    sys.exit(main())
