"""Synonyms of the intended sense (paper §3.7 "Sentence Diversity").

:class:`SynonymsWordNet` reads WordNet 3.0 through NLTK (laid out by `scripts/setup.d/20-captions.sh`
under ``$VENV/nltk_data``; ``NLTK_DATA`` overrides). The intended sense of a lexicon word is the most
frequent WordNet sense of its part of speech whose lexicographer file suits what the word names
(nouns name physical things: noun.shape, noun.artifact, noun.object, noun.substance; verbs name
motions: verb.motion, verb.contact); a substitute is another lemma of that synset, re-inflected to
the original's form. :class:`SynonymsConceptNet` adds /r/Synonym edges from a local ConceptNet
assertions file (no senses there: its candidates rely on the similarity filter).
"""

from __future__ import annotations

import csv
import gzip
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .model import CaptionError
from .realise import Piece, Template, inflect_word

PREFERRED_LEXNAMES = {
    "n": ("noun.shape", "noun.artifact", "noun.object", "noun.substance"),
    "v": ("verb.motion", "verb.contact"),
}

# WordNet verb frames without an object: "Something ----s", "Somebody ----s", "It is ----ing",
# "Something is ----ing PP", "Something ----s Adjective/Noun", "Somebody ----s Adjective",
# "Something ----s to somebody", "Somebody ----s on something", "Somebody ----s PP", ...
INTRANSITIVE_FRAMES = {1, 2, 3, 4, 6, 7, 12, 13, 22, 23, 27}


@dataclass(frozen=True, slots=True)
class Candidate:
    lemma: str               # the synonym, spaces for underscores
    synset: str | None       # WordNet synset name (None for ConceptNet)
    source: str


def _wordnet():
    try:
        from nltk.corpus import wordnet as wn
        wn.ensure_loaded()
    except (ImportError, LookupError) as e:
        raise CaptionError("WordNet for NLTK is not installed: run scripts/setup.sh "
                           "(Debian wordnet-base + wordnet-sense-index laid out under $VENV/nltk_data)") from e
    return wn


class SynonymsWordNet:
    """WordNet synonyms of the intended sense."""

    source = "wordnet"

    def __init__(self):
        self.wn = _wordnet()
        self._sense: dict = {}

    def sense(self, lemma: str, pos: str):
        """The intended synset of a lexicon word (see module doc), or None."""
        key = (lemma, pos)
        if key not in self._sense:
            syns = self.wn.synsets(lemma.replace(" ", "_"), pos)
            pref = PREFERRED_LEXNAMES.get(pos)
            chosen = None
            if pref:     # the most frequent sense among the suitable lexicographer files
                chosen = next((s for s in syns if s.lexname() in pref), None)
            self._sense[key] = chosen if chosen is not None else (syns[0] if syns else None)
        return self._sense[key]

    def transitive_only(self, verb: str) -> bool:
        """True when the verb's intended sense has no intransitive frame ("Something ----s"):
        such a verb describes its subject in the passive ("is dropped"), not as "drops"."""
        head = verb.split(" ")[0]
        s = self.sense(head, "v")
        if s is None:
            return False
        lemma = next((l for l in s.lemmas() if l.name() == head), None)
        frames = set(lemma.frame_ids() if lemma is not None else s.frame_ids())
        return bool(frames) and not (frames & INTRANSITIVE_FRAMES)

    def candidates(self, lemma: str, pos: str) -> list[Candidate]:
        s = self.sense(lemma, pos)
        if s is None:
            return []
        out = []
        for name in s.lemma_names():
            w = name.replace("_", " ")
            if w.lower() == lemma.lower() or not w.isascii() or any(c.isupper() or c.isdigit() for c in w):
                continue
            out.append(Candidate(lemma=w, synset=s.name(), source=self.source))
        return out


class SynonymsConceptNet:
    """Synonyms from a local ConceptNet 5 assertions file (CSV, tab-separated, optionally gzipped)."""

    source = "conceptnet"

    def __init__(self, path):
        path = Path(path)
        if not path.is_file():
            raise CaptionError(f"ConceptNet assertions file not found: {path}")
        self.syn: dict = {}
        opener = gzip.open if path.suffix == ".gz" else open
        with opener(path, "rt", encoding="utf-8", newline="") as fh:
            for row in csv.reader(fh, delimiter="\t"):
                if len(row) < 4 or row[1] != "/r/Synonym":
                    continue
                a, b = _cn_term(row[2]), _cn_term(row[3])
                if a and b and a[0] != b[0]:
                    self.syn.setdefault(a, set()).add(b[0])
                    self.syn.setdefault((b[0], b[1]), set()).add(a[0])

    def candidates(self, lemma: str, pos: str) -> list[Candidate]:
        words = self.syn.get((lemma, pos), set()) | self.syn.get((lemma, None), set())
        return [Candidate(lemma=w, synset=None, source=self.source) for w in sorted(words)]


def _cn_term(uri: str):
    parts = uri.split("/")
    if len(parts) < 4 or parts[1] != "c" or parts[2] != "en":
        return None
    pos = parts[4] if len(parts) > 4 and parts[4] in ("n", "v", "a", "r", "s") else None
    return parts[3].replace("_", " "), ("a" if pos == "s" else pos)


class Substituter:
    """Replaces nouns, verbs, adjectives and adverbs of a template with synonyms."""

    def __init__(self, sources, *, rate: float = 0.4):
        self.sources = list(sources)
        self.rate = rate
        self._cache: dict = {}

    def candidates(self, lemma: str, pos: str) -> list[Candidate]:
        key = (lemma, pos)
        if key not in self._cache:
            seen, out = set(), []
            for src in self.sources:
                for c in src.candidates(lemma, pos):
                    if c.lemma not in seen:
                        seen.add(c.lemma)
                        out.append(c)
            self._cache[key] = out
        return self._cache[key]

    def substitute(self, template: Template, rng: np.random.Generator) -> tuple[list, list]:
        """New pieces with some words replaced, and a record of each substitution."""
        pieces, subs = [], []
        for i, p in enumerate(template.pieces):
            if p.pos and p.lemma and rng.random() < self.rate:
                cands = self.candidates(p.lemma, p.pos)
                if cands:
                    c = cands[int(rng.integers(len(cands)))]
                    new = inflect_word(c.lemma, p.form) if p.form else c.lemma
                    subs.append({"index": i, "original": p.text, "original_lemma": p.lemma, "replacement": new, "lemma": c.lemma,
                                 "synset": c.synset, "source": c.source, "pos": p.pos})
                    p = Piece(**{k: getattr(p, k) for k in Piece.__slots__})
                    p.text = new
            pieces.append(p)
        return pieces, subs
