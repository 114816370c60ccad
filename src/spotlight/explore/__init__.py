"""Interactive perception: discover which switch controls which lamp by operating the switches.

For every switch of a :class:`~spotlight.scene_graph.SceneGraph` the robot looks at the lamps,
operates the switch's motion primitives one at a time, looks again and asks a VLM, for each lamp,
whether it changed (the paper's Sec. IV "Extending the Scene Graph"). A change adds a
``controls`` edge with its evidence and sets the lamp's state. Each "after" image is reused as the
next "before". Two strategies:

- ``"single"`` (the paper's): every primitive once, every lamp asked once; one "changed" verdict
  makes an edge. Exact with a perfect VLM, fragile with a noisy one.
- ``"verify"``: re-toggles and re-asks, per (primitive, lamp), until the "changed" and "no change"
  votes differ by ``margin`` (a sequential test), asking only about lamps still undecided.

The policy is one :class:`WiringConfig`; per-call data (journal, ids, views, ``operate``) are
arguments: ``discover_wiring(robot, graph, vlm, WiringConfig(strategy="single"))``.

Everything done is appended to a JSON-lines journal (when ``journal`` is given), so an exploration
interrupted by a robot failure or a kill resumes from it without repeating any journalled
interaction; :class:`Journal` (``state=``) also saves a snapshot of the caller's world with every
event, so that a simulated world can be put back as the journal last saw it.
"""

from __future__ import annotations

from spotlight.explore._config import WiringConfig
from spotlight.explore._discover import discover_wiring
from spotlight.explore._journal import Journal
from spotlight.explore._operate import pipeline_operate
from spotlight.explore._records import WiringReport
from spotlight.explore._robot import plan_lamp_views

__all__ = [
    "Journal",
    "WiringConfig",
    "WiringReport",
    "discover_wiring",
    "pipeline_operate",
    "plan_lamp_views",
]
