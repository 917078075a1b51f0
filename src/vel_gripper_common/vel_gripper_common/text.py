"""Refusal reasons name the value, but never echo a megabyte of it back."""

from __future__ import annotations

#: How much of a refused value a reason quotes (characters of its repr).
EXCERPT_CHARS = 80


def excerpt(value: object, limit: int = EXCERPT_CHARS) -> str:
    """``repr(value)``, cut to ``limit`` characters with the full length named."""
    text = repr(value)
    if len(text) <= limit:
        return text
    return f"{text[:limit]}... ({len(text)} characters)"
