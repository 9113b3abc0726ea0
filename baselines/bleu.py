"""Sentence BLEU of one query against every text of a large set, vectorised.

The score is sacrebleu's `sentence_bleu(query, [text])` with its default settings (13a
tokenisation, exponential smoothing, effective order, n-grams up to 4) on lowercased words, whose
13a tokens are the words themselves (they carry no punctuation). The query is the hypothesis and
each text a reference. Tests check the scores against sacrebleu.

The texts' n-grams are counted once into sparse matrices (texts x distinct n-grams), built with
numpy, not per text. A query then only touches the columns of its own n-grams: clipped matches for
all texts come from one `bincount` per order.
"""

from __future__ import annotations

import numpy as np
from scipy import sparse

MAX_ORDER = 4


class BleuIndex:
    def __init__(self, texts: list[list[str]]):
        self.n_texts = len(texts)
        lengths = np.array([len(t) for t in texts], dtype=np.int64)
        self.lengths = lengths
        vocabulary: dict[str, int] = {}
        flat = np.fromiter((vocabulary.setdefault(w.lower(), len(vocabulary)) for t in texts for w in t),
                           dtype=np.int64, count=int(lengths.sum()))
        self.vocabulary = vocabulary
        doc = np.repeat(np.arange(self.n_texts), lengths)
        starts = np.repeat(np.cumsum(lengths) - lengths, lengths)
        position = np.arange(len(flat)) - starts
        self.keys, self.columns = [], []  # per order: sorted distinct n-gram keys, CSC counts
        previous = flat
        for n in range(1, MAX_ORDER + 1):
            if n > 1:
                # The key of an n-gram: (id of its first n-1 words, last word), made compact again.
                ok = np.arange(len(flat) - n + 1)
                previous = previous[:-1] * (len(vocabulary) + 1) + flat[n - 1 :]
                ok = ok[position[: len(ok)] + n <= lengths[doc[: len(ok)]]]
            else:
                ok = np.arange(len(flat))
            keys, inverse = np.unique(previous[ok], return_inverse=True)
            counts = sparse.csc_matrix((np.ones(len(ok), np.int32), (doc[ok], inverse)), shape=(self.n_texts, len(keys)))
            counts.sum_duplicates()
            self.keys.append(keys)
            self.columns.append(counts)
            # Compact ids for the next order (positions not starting an n-gram get -1).
            ids = np.full(len(previous), -1, dtype=np.int64)
            ids[ok] = inverse
            previous = np.where(ids >= 0, ids, 0)

    def _query_columns(self, tokens: list[str]):
        """For each order: (column ids of the query's n-grams found in the index, their counts)."""
        word_ids = [self.vocabulary.get(t.lower(), -1) for t in tokens]
        out = []
        previous = np.array(word_ids, dtype=np.int64)
        known = previous >= 0
        for n in range(1, MAX_ORDER + 1):
            if n > 1:
                base = len(self.vocabulary) + 1
                previous = previous[:-1] * base + np.array(word_ids[n - 1 :], dtype=np.int64)
                known = known[:-1] & (np.array(word_ids[n - 1 :]) >= 0)
            keys = self.keys[n - 1]
            where = np.searchsorted(keys, previous)
            found = known & (where < len(keys))
            found[found] = keys[where[found]] == previous[found]
            columns, counts = np.unique(where[found], return_counts=True)
            out.append((columns, counts))
            ids = np.where(found, where, -1)
            known = ids >= 0
            previous = np.where(known, ids, 0)
        return out

    def matches(self, tokens: list[str]) -> np.ndarray:
        """Clipped n-gram matches (orders x texts) of the query against every text."""
        matches = np.zeros((MAX_ORDER, self.n_texts))
        for n, (columns, counts) in enumerate(self._query_columns(tokens)):
            if len(columns) == 0:
                continue
            matrix = self.columns[n]
            starts, ends = matrix.indptr[columns], matrix.indptr[columns + 1]
            take = np.concatenate([np.arange(a, b) for a, b in zip(starts, ends)])
            clipped = np.minimum(matrix.data[take], np.repeat(counts, ends - starts))
            matches[n] = np.bincount(matrix.indices[take], weights=clipped, minlength=self.n_texts)
        return matches

    def scores(self, tokens: list[str]) -> np.ndarray:
        """sentence_bleu(query, [text]) for every text, in [0, 100]."""
        return bleu_from_counts(self.matches(tokens), len(tokens), self.lengths)

    def best(self, tokens: list[str]) -> tuple[int, float]:
        """The text with the highest BLEU (the first of equals) and its score.

        The same result as `scores(tokens).argmax()`, faster: texts that share a word but no
        bigram with the query have orders 2..4 smoothed to constants, so their score needs only
        the unigram matches and the brevity penalty.
        """
        matches = self.matches(tokens)
        hyp_len = len(tokens)
        if hyp_len < 2:
            s = bleu_from_counts(matches, hyp_len, self.lengths)
            i = int(np.argmax(s))
            return i, float(s[i])
        shares_word = matches[0] > 0
        full = np.flatnonzero(matches[1] > 0)
        only = np.flatnonzero(shares_word & (matches[1] == 0))
        best_index, best_score = 0, 0.0
        if len(full):
            s = bleu_from_counts(matches[:, full], hyp_len, self.lengths[full])
            i = int(np.argmax(s))
            best_index, best_score = int(full[i]), float(s[i])
        if len(only):
            eff = min(MAX_ORDER, hyp_len)
            totals = np.array([hyp_len - n for n in range(eff)], dtype=float)
            # Orders 2..eff without a match: precision 100 / (2^(n-1) total_n).
            constant = np.sum(np.log(100.0 / (2.0 ** np.arange(1, eff) * totals[1:])))
            ref = self.lengths[only]
            log_score = (np.log(100.0 * matches[0, only] / totals[0]) + constant) / eff
            log_score += np.where(hyp_len < ref, 1.0 - ref / hyp_len, 0.0)
            i = int(np.argmax(log_score))
            score = float(np.exp(log_score[i]))
            if score > best_score or (score == best_score and only[i] < best_index):
                best_index, best_score = int(only[i]), score
        return best_index, best_score


def bleu_from_counts(matches: np.ndarray, hyp_len: int, ref_lengths: np.ndarray) -> np.ndarray:
    """sacrebleu's sentence BLEU from clipped n-gram matches (orders x texts) of one hypothesis.

    Only texts sharing a word with the hypothesis can score above 0 (a longer n-gram match implies
    its words match), so the arithmetic runs on those alone, in the log domain.
    """
    totals = np.array([max(hyp_len - n, 0) for n in range(MAX_ORDER)], dtype=float)
    eff_order = int((totals > 0).sum())
    score = np.zeros(len(ref_lengths))
    if eff_order == 0:
        return score
    candidates = np.flatnonzero(matches[0] > 0)
    counts = matches[:eff_order, candidates]
    zero = counts == 0
    log_total = np.log(totals[:eff_order])[:, None]
    # log precision: log(100 c / total), or with exp smoothing log(100 / (2^k total)) for the k-th
    # order without a match.
    log_precision = np.where(zero, -np.cumsum(zero, axis=0) * np.log(2.0), np.log(np.maximum(counts, 1)))
    log_score = np.log(100.0) + (log_precision - log_total).mean(axis=0)
    ref = ref_lengths[candidates]
    log_score += np.where(hyp_len < ref, 1.0 - ref / hyp_len, 0.0)  # brevity penalty
    score[candidates] = np.exp(log_score)
    return score
