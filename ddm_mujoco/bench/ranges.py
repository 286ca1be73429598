"""Index ranges typed on the command line: ``--seeds 0-49``, ``--worlds 3,7,11`` (or a mix)."""

from __future__ import annotations


def parse_indices(text: str, option: str, example: str) -> list[int]:
    """The integers >= 0 that ``text`` lists, in its order (``a-b`` is a to b inclusive). A
    ValueError names ``option``, the part it cannot read and an ``example`` of what it takes."""
    out: list[int] = []
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        a, sep, b = part.partition("-")
        if not (a.strip().isdigit() and (not sep or b.strip().isdigit())):
            raise ValueError(f"{option}: cannot read {part!r} (integers >= 0, e.g. {example})")
        lo, hi = int(a), int(b) if sep else int(a)
        if hi < lo:
            raise ValueError(
                f"{option}: the range {part!r} is empty (it must run upward, e.g. {example})"
            )
        out += range(lo, hi + 1)
    if not out:
        raise ValueError(f"{option}: no indices in {text!r} (e.g. {example})")
    return out
