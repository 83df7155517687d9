"""Chinese read as words: jieba's accurate mode over the driving dictionary.

:func:`zh_words` segments a text with jieba (a dictionary segmenter), the lexicon's ``[words]
zh_segmenter`` list added to its dictionary for the driving words it would split. Its own module so
that the clause rules (:mod:`mad_data.demos.clauses`) and the rules of Chinese read alone
(:mod:`mad_data.demos.zh`) both read words without importing each other.
"""

from __future__ import annotations

import logging
import warnings
from functools import cache, lru_cache

from mad_data.demos.lexicon import lexicon


@cache
def _tokenizer():
    # jieba compiles a few regexes with invalid escapes (a compile-time warning on first import)
    # and logs its dictionary loading at DEBUG: neither is ours to show
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import jieba
    logging.getLogger("jieba").setLevel(logging.WARNING)
    tokenizer = jieba.Tokenizer()
    for word in lexicon().zh_segmenter:
        tokenizer.add_word(word, freq=100000)
    return tokenizer


@lru_cache(maxsize=512)
def zh_words(text: str) -> tuple[tuple[str, int, int], ...]:
    """The words of a Chinese text as (word, start, end), by jieba's accurate mode (no HMM for
    unknown words: the same dictionary always gives the same words)."""
    words, position = [], 0
    for word in _tokenizer().cut(text, HMM=False):
        words.append((word, position, position + len(word)))
        position += len(word)
    return tuple(words)
