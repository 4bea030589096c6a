"""The committed robot description and an editable copy of it, for the description tests."""

from __future__ import annotations

from pathlib import Path

DESCRIPTION = Path(__file__).resolve().parents[1] / "robots" / "astribot_s1" / "astribot_s1.toml"


def edited_description(tmp_path: Path, old: str, new: str, count: int = 1) -> Path:
    """A copy of the description TOML with ``old`` replaced by ``new`` (it must occur)."""
    text = DESCRIPTION.read_text()
    assert old in text, f"{old!r} not in the description"
    target = tmp_path / DESCRIPTION.name
    target.write_text(text.replace(old, new, count))
    return target
