"""Reading the meshcat scenes the viewer exports (shared by the visualization tests)."""

from __future__ import annotations

from hybrid_pin import visualization as vis_mod


def command_types(html: str) -> list[str]:
    import base64
    import json

    import umsgpack

    block = vis_mod.COMMANDS_RE.search(html).group(1)
    return [umsgpack.unpackb(base64.b64decode(c))["type"] for c in json.loads(block)]
