"""Back-translation (en -> pivot -> en) as a pluggable paraphraser, from local models only.

A paraphraser spec is ``"LANG=FORWARD_DIR,BACKWARD_DIR"`` (e.g. ``fr=models/opus-mt-en-fr,models/opus-mt-fr-en``).
Each directory is either a Hugging Face seq2seq model directory (MarianMT: ``config.json`` plus a
tokenizer) loaded with transformers (``local_files_only``), or an Argos Translate / CTranslate2
package (``model/model.bin`` or ``model.bin`` plus ``sentencepiece.model``) loaded with ctranslate2 +
sentencepiece. Nothing is downloaded. With no spec the stage is skipped and every caption's
provenance says so.
"""

from __future__ import annotations

from pathlib import Path

from .model import CaptionError


class TranslatorHF:
    """A local Hugging Face seq2seq model directory (MarianMT and the like)."""

    def __init__(self, path):
        self.path = str(path)
        try:
            from transformers import AutoModelForSeq2SeqLM, AutoTokenizer
        except ImportError as e:
            raise CaptionError("back-translation with MarianMT needs transformers (installed with "
                               "sentence-transformers by scripts/setup.sh)") from e
        try:
            self.tokenizer = AutoTokenizer.from_pretrained(self.path, local_files_only=True)
            self.model = AutoModelForSeq2SeqLM.from_pretrained(self.path, local_files_only=True).eval()
        except (OSError, ValueError) as e:
            raise CaptionError(f"cannot load the translation model in {self.path}: {e}") from e

    def translate(self, texts: list[str], *, max_new_tokens: int = 96) -> list[str]:
        import torch
        enc = self.tokenizer(texts, return_tensors="pt", padding=True, truncation=True)
        with torch.no_grad():
            out = self.model.generate(**enc, max_new_tokens=max_new_tokens, num_beams=1, do_sample=False)
        return [t.strip() for t in self.tokenizer.batch_decode(out, skip_special_tokens=True)]


class TranslatorCT2:
    """An Argos Translate package or a bare CTranslate2 model directory with a SentencePiece model."""

    def __init__(self, path):
        path = Path(path)
        model_dir = path / "model" if (path / "model" / "model.bin").is_file() else path
        sp = next((p for p in (path / "sentencepiece.model", model_dir / "sentencepiece.model") if p.is_file()), None)
        if sp is None:
            raise CaptionError(f"{path}: no sentencepiece.model beside the CTranslate2 model")
        try:
            import ctranslate2
            import sentencepiece
        except ImportError as e:
            raise CaptionError("Argos/CTranslate2 models need: pip install ctranslate2 sentencepiece") from e
        self.path = str(path)
        self.translator = ctranslate2.Translator(str(model_dir), device="cpu")
        self.sp = sentencepiece.SentencePieceProcessor(model_file=str(sp))

    def translate(self, texts: list[str], *, max_new_tokens: int = 96) -> list[str]:
        toks = [self.sp.encode(t, out_type=str) for t in texts]
        res = self.translator.translate_batch(toks, max_decoding_length=max_new_tokens, beam_size=1)
        return [self.sp.decode(r.hypotheses[0]).strip() for r in res]


def load_translator(path):
    """A translator for a local model directory (kind detected from its files)."""
    p = Path(path)
    if not p.is_dir():
        raise CaptionError(f"translation model directory not found: {p}")
    if (p / "config.json").is_file():
        return TranslatorHF(p)
    if (p / "model.bin").is_file() or (p / "model" / "model.bin").is_file():
        return TranslatorCT2(p)
    raise CaptionError(f"{p}: neither a Hugging Face model directory (config.json) nor a CTranslate2/Argos "
                       "package (model.bin)")


class ParaphraserBackTranslation:
    """en -> pivot -> en through one or more pivot languages; each caption uses one pivot."""

    def __init__(self, pivots: list):
        if not pivots:
            raise CaptionError("back-translation needs at least one pivot language")
        self.pivots = pivots         # [(lang, forward, backward)]

    @property
    def name(self) -> str:
        return "backtranslation:" + ",".join(lang for lang, _, _ in self.pivots)

    def paraphrase(self, texts: list[str], pivot: int) -> list[str]:
        lang, fwd, back = self.pivots[pivot % len(self.pivots)]
        return back.translate(fwd.translate(texts))


def parse_spec(spec: str) -> tuple[str, str, str]:
    lang, sep, dirs = spec.partition("=")
    parts = dirs.split(",")
    if not sep or not lang or len(parts) != 2 or not all(parts):
        raise CaptionError(f"bad paraphraser spec {spec!r}: expected LANG=FORWARD_DIR,BACKWARD_DIR")
    return lang, parts[0], parts[1]


def load_paraphraser(specs) -> ParaphraserBackTranslation:
    pivots = []
    for spec in specs:
        lang, f, b = parse_spec(spec)
        pivots.append((lang, load_translator(f), load_translator(b)))
    return ParaphraserBackTranslation(pivots)


def apply_paraphraser(para, recs: list, *, similarity=None) -> None:
    """Back-translate each caption; spans are re-grounded where their words survive verbatim."""
    by_pivot: dict = {}
    for k, r in enumerate(recs):
        by_pivot.setdefault(k % len(para.pivots), []).append(r)
    for pivot, group in by_pivot.items():
        outs = para.paraphrase([r["text"] for r in group], pivot)
        scores = similarity.similarity([r["provenance"][0]["text"] for r in group], outs) if similarity else None
        for j, (r, out) in enumerate(zip(group, outs)):
            stage = {"stage": "backtranslation", "pivot": para.pivots[pivot][0], "text": out,
                     "models": [para.pivots[pivot][1].path, para.pivots[pivot][2].path]}
            keep = bool(out)
            if scores is not None:
                s = float(scores[j])
                stage.update(similarity=s, threshold=similarity.threshold)
                keep = keep and similarity.keep(s)
            stage["kept"] = keep
            if keep:
                spans, lost = regrounded(out, r["spans"])
                stage["spans_lost"] = lost
                r["text"], r["spans"] = out, spans
                if scores is not None:
                    r["similarity"] = stage["similarity"]
            r["provenance"].append(stage)


def regrounded(text: str, spans: list) -> tuple[list, int]:
    """Spans of the original words found in ``text`` (first unused occurrence, case-insensitive)."""
    low, out, used, lost = text.lower(), [], set(), 0
    for s in spans:
        if s["kind"] == "mention":
            continue
        w = s["text"].lower()
        start = low.find(w)
        while start >= 0 and (start, w) in used:
            start = low.find(w, start + 1)
        if start < 0 or not w:
            lost += 1
            continue
        used.add((start, w))
        out.append({**s, "start": start, "end": start + len(w), "text": text[start:start + len(w)]})
    return out, lost
