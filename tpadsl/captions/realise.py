"""Random sentences from a scene's language model (paper §3.7), with grounding.

A sentence is first given a structure (SVOP, SVO, SV, SVP, passive OVS, fronted preposition...),
a tense and, per noun phrase, two non-overlapping descriptor sets (adjectives before the noun, the
rest in a "that is ..." clause; complements only in the clause). The result is a :class:`Template`:
a list of :class:`Piece` (words with the object/feature, dynamic model or relation they express)
that :func:`render` joins into text and character spans. Articles are resolved at render time, so
a synonym that starts with a vowel still gets "an". Inflection is lemminflect's, articles, plurals
and numbers inflect's.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np

from .model import NounPhrase, SceneModel, Word

TENSES = ("present_simple", "past_simple", "present_progressive", "past_progressive", "present_perfect",
          "future_simple")
STRUCTURES = ("SVOP", "SVO", "SV", "SVP", "PSVO", "OVS", "OVSP")
_STRUCT_W = {"SVOP": 3, "SVO": 2, "SV": 1, "SVP": 1, "PSVO": 1, "OVS": 1.5, "OVSP": 1.5}
_PRE_SIZES = (0.3, 0.45, 0.25)          # adjectives before the noun: 0, 1, 2
_POST_SIZES = (0.55, 0.3, 0.15)         # descriptors in the clause: 0, 1, 2
_ADV_SIZES = (0.3, 0.45, 0.25)          # adverbs of the verb: 0, 1, 2
_PREP_SIZES = (0.35, 0.45, 0.2)         # global prepositions: 0, 1, 2


@dataclass(slots=True, kw_only=True)
class Piece:
    """A word or phrase of a caption. ``lemma``/``pos``/``form`` let synonyms re-inflect it."""

    text: str
    ref: dict | None = None         # what it expresses (grounding); None for function words
    kind: str | None = None         # noun | adjective | adverb | complement | preposition | verb | relation
    lemma: str | None = None
    pos: str | None = None          # WordNet POS: n v a r
    form: str | None = None         # Penn tag used to inflect (NN NNS VB VBZ VBD VBG VBN)
    article: str | None = None      # "indef" | "def": resolved against the next word when rendered
    mention: tuple = ()             # object ids whose noun phrase this piece belongs to
    punct: bool = False


@dataclass(slots=True, kw_only=True)
class Template:
    """A sampled sentence before rendering."""

    pieces: list
    structure: str
    tense: str
    voice: str
    words: dict = field(default_factory=dict)   # chosen lexicon word per grounded feature


# ---- inflection (lemminflect / inflect, loaded once) ---------------------------------------------
_ENGINE = None


def _inflect_engine():
    global _ENGINE
    if _ENGINE is None:
        import inflect
        _ENGINE = inflect.engine()
    return _ENGINE


@functools.lru_cache(maxsize=65536)
def inflect_word(lemma: str, form: str | None) -> str:
    """Inflect a (possibly multi-word) lemma: the head is the last word of a noun, the first of a verb."""
    if not form or form in ("NN", "VB", "JJ", "RB"):
        return lemma
    from lemminflect import getInflection
    parts = lemma.split(" ")
    i = len(parts) - 1 if form.startswith("NN") else 0
    got = getInflection(parts[i], tag=form)
    if not got:
        got = (_inflect_engine().plural_noun(parts[i]),) if form == "NNS" else (parts[i],)
    parts[i] = got[0]
    return " ".join(parts)


def indefinite_article(phrase: str) -> str:
    """'a' or 'an' for the phrase that follows (inflect's rules: "an hour", "a unicorn")."""
    return _article_of_word(phrase.split(" ", 1)[0])


@functools.lru_cache(maxsize=65536)
def _article_of_word(word: str) -> str:
    return _inflect_engine().a(word).split(" ", 1)[0]


# ---- rendering ---------------------------------------------------------------------------------
def render(pieces: list) -> tuple[str, list]:
    """Join pieces into a capitalised sentence; return the text and its grounding spans."""
    texts = []
    for i, p in enumerate(pieces):
        t = p.text
        if p.article == "indef":
            nxt = next((q.text for q in pieces[i + 1:] if q.text and not q.punct), "thing")
            t = indefinite_article(nxt)
        elif p.article == "def":
            t = "the"
        texts.append(t)
    out, spans, starts = [], [], []
    pos = 0
    for p, t in zip(pieces, texts):
        if out and not p.punct:
            out.append(" ")
            pos += 1
        starts.append(pos)
        out.append(t)
        pos += len(t)
    text = "".join(out)
    if text:
        text = text[0].upper() + text[1:]
    mentions: dict[str, list[int]] = {}
    for p, s, t in zip(pieces, starts, texts):
        if p.ref is not None:
            spans.append({"start": s, "end": s + len(t), "text": text[s:s + len(t)], "kind": p.kind, **p.ref})
        for oid in p.mention:
            m = mentions.setdefault(oid, [s, s + len(t)])
            m[0], m[1] = min(m[0], s), max(m[1], s + len(t))
    for oid, (s, e) in mentions.items():
        spans.append({"start": s, "end": e, "text": text[s:e], "kind": "mention", "object": oid})
    spans.sort(key=lambda d: (d["start"], -d["end"]))
    return text, spans


# ---- sampling ----------------------------------------------------------------------------------
def _weighted(rng: np.random.Generator, weights) -> int:
    """An index drawn with the given (unnormalised) weights; one uniform draw (numpy's
    ``choice(p=...)`` costs ~30 us a call, which dominated template sampling)."""
    u = rng.random() * sum(weights)
    acc = 0.0
    for i, w in enumerate(weights):
        acc += w
        if u < acc:
            return i
    return len(weights) - 1


def _size(rng: np.random.Generator, probs, limit: int) -> int:
    return _weighted(rng, probs[: limit + 1])


def _subset(rng: np.random.Generator, n: int, k: int) -> list:
    """k distinct indices of range(n), sorted."""
    return sorted(int(i) for i in rng.permutation(n)[:k]) if k else []


def _pick_word(rng: np.random.Generator, w: Word) -> str:
    """A word of a label; the first (preferred) one twice as likely as each other."""
    if len(w.words) == 1:
        return w.words[0]
    return w.words[_weighted(rng, (2.0,) + (1.0,) * (len(w.words) - 1))]


def _join(items: list, conj: str | None = "and") -> list:
    """Pieces lists joined as "x", "x and y", "x, y and z" (conj None: "x, y, z")."""
    out: list = []
    for i, it in enumerate(items):
        if i and i == len(items) - 1 and conj:
            out.append(Piece(text=conj))
        elif i:
            out.append(Piece(text=",", punct=True))
        out.extend(it)
    return out


_POS = {"noun": "n", "verb": "v", "adjective": "a", "adverb": "r"}


def _word_piece(rng, w: Word, *, form=None, mention=()) -> Piece:
    word = _pick_word(rng, w)
    pos = _POS.get(w.kind)
    return Piece(text=inflect_word(word, form) if form else word, ref=dict(w.ref), kind=w.kind, lemma=word,
                 pos=pos, form=form, mention=mention)


def _be(tense: str, plural: bool) -> str:
    past = tense.startswith("past")
    return ("were" if plural else "was") if past else ("are" if plural else "is")


class Realiser:
    """Samples :class:`Template` objects for a :class:`SceneModel`.

    ``patient_verbs``: verbs that take no intransitive use (WordNet frames); a model without an
    object describes its subject with them in the passive ("a cone is thrown downwards").
    """

    def __init__(self, sm: SceneModel, *, patient_verbs=frozenset()):
        self.sm = sm
        self.patient_verbs = patient_verbs

    def noun_phrase(self, rng, oid: str, *, tense: str, clause: bool = True, definite=None,
                    adj_conj: str | None = "and") -> list:
        np_: NounPhrase = self.sm.objects[oid]
        m = (oid,)
        adjs = list(np_.adjectives)
        order = rng.permutation(len(adjs)) if adjs else []
        n_pre = _size(rng, _PRE_SIZES, len(adjs))
        pre = sorted(order[:n_pre])                        # lexicon order before the noun
        rest = [adjs[i] for i in sorted(order[n_pre:])] + list(np_.complements)
        n_post = _size(rng, _POST_SIZES, len(rest)) if clause else 0
        post_idx = _subset(rng, len(rest), n_post)
        if definite is None:
            definite = rng.random() < 0.3
        out = [Piece(text="", article="def" if definite else "indef", mention=m)]
        out += _join([[_word_piece(rng, adjs[i], mention=m)] for i in pre], adj_conj)
        for p in out[1:]:
            p.mention = m
        out.append(_word_piece(rng, np_.noun, form="NN", mention=m))
        if post_idx:
            descr = [[_word_piece(rng, rest[i], mention=m)] for i in post_idx]
            joined = _join(descr)
            for p in joined:
                p.mention = m
            out += [Piece(text="that", mention=m), Piece(text=_be(tense, False), mention=m)] + joined
        return out

    def verb_group(self, rng, *, tense: str, passive: bool, plural: bool = False, adverb_first=None,
                   word: str | None = None) -> list:
        v = self.sm.verb
        if passive:
            aux = {"present_simple": [_be(tense, plural)], "past_simple": [_be(tense, plural)],
                   "present_progressive": [_be(tense, plural), "being"], "past_progressive": [_be(tense, plural), "being"],
                   "present_perfect": ["have" if plural else "has", "been"], "future_simple": ["will", "be"]}[tense]
            form = "VBN"
        else:
            aux, form = {"present_simple": ([], "VB" if plural else "VBZ"), "past_simple": ([], "VBD"),
                         "present_progressive": ([_be(tense, plural)], "VBG"),
                         "past_progressive": ([_be(tense, plural)], "VBG"),
                         "present_perfect": (["have" if plural else "has"], "VBN"),
                         "future_simple": (["will"], "VB")}[tense]
        out = [Piece(text=a) for a in aux]
        if adverb_first is not None:
            out.append(adverb_first)
        word = word or _pick_word(rng, v)
        p = Piece(text=inflect_word(word, form), ref={**v.ref, "tense": tense, "voice": "passive" if passive else "active"},
                  kind="verb", lemma=word, pos="v", form=form)
        out.append(p)
        return out

    def adverbs(self, rng) -> list:
        if self.sm.subject is None:
            return []
        advs = list(self.sm.objects[self.sm.subject].adverbs)
        n = _size(rng, _ADV_SIZES, len(advs))
        idx = _subset(rng, len(advs), n)
        return [_word_piece(rng, advs[i]) for i in idx]

    def prepositions(self, rng) -> list:
        preps = list(self.sm.prepositions)
        n = _size(rng, _PREP_SIZES, len(preps))
        if n == 0 and preps:
            n = 1
        idx = _subset(rng, len(preps), n)
        return _join([[_word_piece(rng, preps[i])] for i in idx])

    def structures(self) -> list:
        sm = self.sm
        if sm.verb is None:
            return []
        out = ["SVOP", "SVO", "SV", "SVP", "PSVO"]
        if sm.objects_of_verb:
            out = ["SVOP", "SVO", "PSVO", "OVS", "OVSP"]
        if not sm.prepositions:
            out = [s for s in out if "P" not in s] or ["SVO"]
        return out

    def sample(self, rng: np.random.Generator) -> Template:
        """One random sentence template."""
        sm = self.sm
        tense = TENSES[int(rng.integers(len(TENSES)))]
        structs = self.structures()
        if not structs:
            return self._bystanders_only(rng, tense)
        structure = structs[_weighted(rng, [_STRUCT_W[s] for s in structs])]
        passive = structure.startswith("OVS")
        word = _pick_word(rng, sm.verb)
        patient = not sm.objects_of_verb and word in self.patient_verbs
        use_obj = "O" in structure
        advs = self.adverbs(rng)
        adverb_first = None
        if advs and " " not in advs[0].text and advs[0].text.endswith("ly") and rng.random() < 0.3:
            adverb_first = advs.pop(0)
        subj = self.noun_phrase(rng, sm.subject, tense=tense)
        objs = [self.noun_phrase(rng, o, tense=tense) for o in sm.objects_of_verb]
        rel: list = []
        if sm.relation is not None and sm.relation_objects and use_obj:
            rel = [_word_piece(rng, sm.relation)] + _join(
                [self.noun_phrase(rng, o, tense=tense) for o in sm.relation_objects])
        if passive:
            vg = self.verb_group(rng, tense=tense, passive=True, plural=len(objs) > 1, adverb_first=adverb_first,
                                 word=word)
            body = _join(objs) + vg + advs + [Piece(text="by")] + subj + rel
        else:
            vg = self.verb_group(rng, tense=tense, passive=patient, adverb_first=adverb_first, word=word)
            body = subj + vg + (_join(objs) if objs else []) + advs + rel
        prep = self.prepositions(rng) if "P" in structure else []
        if structure.startswith("P") and prep:
            pieces = prep + [Piece(text=",", punct=True)] + body
        else:
            pieces = body + prep
        pieces += self._bystanders(rng, tense)
        pieces.append(Piece(text=".", punct=True))
        return Template(pieces=pieces, structure=structure, tense=tense,
                        voice="passive" if passive or patient else "active")

    # ---- sub-sentences for objects outside the dynamic model ----------------------------------
    def _groups(self, rng, ids) -> list:
        groups: dict = {}
        for oid in ids:
            np_ = self.sm.objects[oid]
            if np_.complements:
                c = np_.complements[0]
                groups.setdefault(c.ref["label"], (c, []))[1].append(oid)
        return list(groups.values())

    def _bystanders(self, rng, tense: str) -> list:
        out: list = []
        for comp, ids in self._groups(rng, self.sm.bystanders):
            if rng.random() < 0.5:
                continue
            sub = self._group_clause(rng, comp, ids, tense)
            out += [Piece(text=",", punct=True), Piece(text="while" if rng.random() < 0.3 else "and")] + sub
        return out

    def _group_clause(self, rng, comp: Word, ids: list, tense: str) -> list:
        nouns = {self.sm.objects[o].noun.words[0] for o in ids}
        if len(ids) > 1 and len(nouns) == 1 and rng.random() < 0.6:
            word = next(iter(nouns))
            m = tuple(ids)
            w = self.sm.objects[ids[0]].noun
            # one noun grounds every object of the group ("two cubes")
            np_pieces = [Piece(text=_inflect_engine().number_to_words(len(ids)), mention=m),
                         Piece(text=inflect_word(word, "NNS"), ref={**w.ref, "objects": list(ids)}, kind="noun",
                               lemma=word, pos="n", form="NNS", mention=m)]
        else:
            # inside "X and Y" the adjectives of X and Y are joined with commas, not another "and"
            np_pieces = _join([self.noun_phrase(rng, o, tense=tense, clause=False, adj_conj=None) for o in ids])
        plural = len(ids) > 1
        be = "will be" if tense == "future_simple" else _be(tense, plural)
        return np_pieces + [Piece(text=be), _word_piece(rng, comp)]

    def _bystanders_only(self, rng, tense: str) -> Template:
        pieces: list = []
        for comp, ids in self._groups(rng, list(self.sm.objects)):
            if pieces:
                pieces += [Piece(text=",", punct=True), Piece(text="and")]
            pieces += self._group_clause(rng, comp, ids, tense)
        if not pieces:
            pieces = [Piece(text="an empty scene", ref=None)]
        pieces.append(Piece(text=".", punct=True))
        return Template(pieces=pieces, structure="SC", tense=tense, voice="active")
