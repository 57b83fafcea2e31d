"""The live variant of the shipped Foxglove layout: the run-log dashboard
(station/logging/layout.py, owned there) with a Parameters panel and a service-call button
per station service beside it, for ``--live``.

    configs/foxglove/rov-station-live-layout.foxglove-app.json

For the current Foxglove app (2.x, web and desktop): its panel types ``Parameters`` and
``ServiceCall`` (the names and config keys of foxglove-sdk's ``foxglove.layouts``, which is
generated from the app's panel schemas). Foxglove Studio 1.x has no service-call panel, so
there is no 1.x variant: its Parameters panel works with the run-log layout plus a
Parameters panel added by hand, and the services are callable from any client.

Regenerate with ``python -m station.live.layout`` (a test checks the shipped file is what
this module produces and that every button names a service the live server offers).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from station.logging.layout import DASHBOARD, GENERATIONS, classic_layout
from station.paths import config_dir

FILE_NAME = "rov-station-live-layout.foxglove-app.json"
# (service, button text, colour, request payload)
BUTTONS = (
    ("estop", "E-STOP", "#d32f2f", "{}"),
    ("arm", "Arm", "#2e7d32", "{}"),
    ("disarm", "Disarm", "#f57c00", "{}"),
    ("hold", "Hold", "#1976d2", "{}"),
    ("reset", "Reset e-stop", "#616161", "{}"),
    ("clear", "Clear failsafe", "#616161", "{}"),
    ("take_control", "Take control", "#6a1b9a", "{}"),
    ("start_mission", "Start mission", "#00838f", json.dumps({"name": "pool_box"})),
)


def _column(keys: list[str]) -> Any:
    if len(keys) == 1:
        return keys[0]
    return {"first": keys[0], "second": _column(keys[1:]), "direction": "column",
            "splitPercentage": round(100.0 / len(keys), 3)}


def live_layout() -> dict[str, Any]:
    """The layout JSON: the dashboard on the left, Parameters and the buttons on the right."""
    layout = classic_layout(DASHBOARD, GENERATIONS["foxglove-app"])
    configs = layout["configById"]
    configs["Parameters!live"] = {"foxglovePanelTitle": "Parameters: setpoint.*, gains.<axis>.<key>, mode"}
    keys = []
    for service, text, colour, payload in BUTTONS:
        key = f"ServiceCall!{service}"
        configs[key] = {
            "foxglovePanelTitle": f"Service {service}",
            "serviceName": service,
            "requestPayload": payload,
            "layout": "horizontal",
            "buttonText": text,
            "buttonTooltip": f"call {service}: the answer is the outcome the console prints",
            "buttonColor": colour,
            "editingMode": False,
            "timeoutSeconds": 20,
        }
        keys.append(key)
    side = {"first": "Parameters!live", "second": _column(keys), "direction": "column", "splitPercentage": 45}
    layout["layout"] = {"first": layout["layout"], "second": side, "direction": "row", "splitPercentage": 72}
    return layout


def render() -> str:
    return json.dumps(live_layout(), indent=2) + "\n"


def write(folder: Path | None = None) -> Path:
    path = (folder or config_dir() / "foxglove") / FILE_NAME
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(render(), encoding="utf-8")
    return path


if __name__ == "__main__":
    print(write())
