"""Load a campaign spec by built-in name ("table1", "recovery", "smoke") or from a file.

It sits above both ``spec`` (the schema) and ``builtin`` (the named specs, built with the
schema), so neither imports the other back.
"""

from __future__ import annotations

import json
from pathlib import Path

import yaml

from server.autonomy.errors import InvalidCampaignSpec
from server.campaign.builtin import BUILTIN_SPECS
from server.campaign.spec import CampaignSpec, parse_spec


def load_spec(path_or_name: str | Path) -> CampaignSpec:
    """Load a spec file (.yaml/.yml/.json) or a built-in by name ("table1", "recovery", "smoke")."""
    key = str(path_or_name)
    if key in BUILTIN_SPECS:
        return BUILTIN_SPECS[key]()
    path = Path(key)
    if not path.is_file():
        raise InvalidCampaignSpec(
            f"campaign spec {key!r} is neither a file nor a built-in ({sorted(BUILTIN_SPECS)})"
        )
    text = path.read_text()
    try:
        data = json.loads(text) if path.suffix == ".json" else yaml.safe_load(text)
    except (json.JSONDecodeError, yaml.YAMLError) as exc:
        raise InvalidCampaignSpec(f"campaign spec {path} does not parse: {exc}") from None
    return parse_spec(data, str(path))
