"""Affordance benchmark: parser coverage, photometric lamp pre-check vs the simulator, client costs.

Run: ``python benchmarks/affordance.py [--quick]``. Writes ``benchmarks/results/affordance.json``.

Sections
1. **Parser coverage**: answers generated from the simulator's switch catalogue in 5 formats
   (strict JSON, fenced JSON, authors' comma format, key-value lines, free prose with randomised
   synonyms). Counts correct / refused (VLMResponseError) / *wrong* (parsed to another value).
2. **Photometric pre-check** (``photometric_change``) on rendered apartment lamp views with the
   simulator's exposure jitter: how many no-change pairs it lets skip the VLM, and how many real
   changes it would wrongly skip, per threshold; with and without exposure compensation.
3. **Client**: image encoding cost per crop (PNG vs JPEG, 512 px) and the throughput ratio of
   ``complete_many`` with 4 vs 1 requests in flight against a loopback stub that answers in 50 ms.
4. **SimulatedVLM end to end** (when ``spotlight.sim.SimulatedVLM`` exists): predict_affordance on
   test-rig crops, per prompt variant.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine_info, print_table, time_call, write_result

from spotlight.affordance import (
    OpenAICompatibleClient,
    SwitchAffordance,
    VLMClientConfig,
    parse_affordance,
)
from spotlight.affordance._images import encode_image, resize_long_side
from spotlight.affordance._predict import photometric_change
from spotlight.affordance._vlm import VLMRequest
from spotlight.errors import VLMResponseError
from spotlight.geometry import look_at
from spotlight.types import BBox

# -- 1. parser coverage -------------------------------------------------------------------------
_TYPE_WORDS = {
    "push_button": ["push button", "push-button switch", "pushbutton", "press button"],
    "rocker": ["rocker", "rocker switch", "paddle switch", "decora-style rocker"],
    "rotary": ["rotary knob", "turn knob", "dial", "rotating switch"],
    "toggle": ["toggle switch", "toggle lever", "flip switch"],
}
_COUNT_WORDS = {
    1: ["one", "a single", "1"],
    2: ["two", "2", "double"],
    3: ["three", "3"],
    4: ["four", "4"],
}
_NOUN = {"push_button": "buttons", "rocker": "paddles", "rotary": "knobs", "toggle": "levers"}
_ARR_WORDS = {
    "side_by_side": ["side by side", "next to each other", "arranged horizontally", "in a row"],
    "stacked": ["stacked vertically", "one above the other", "on top of each other"],
    "grid": ["in a 2x2 grid", "in a grid"],
}
_SYM_WORDS = {
    "top_bottom": ["with up/down arrows", "press the top or bottom half", "top/bot push"],
    "left_right": ["with left/right arrows", "press the left or right half"],
    "center": ["press in the middle", "with a dot in the centre"],
    "none": ["with no symbols", "without markings", "unmarked", "no symbols present"],
}
_PAPER_TYPE = {"push_button": "push button switch", "rotary": "rotating switch"}
_PAPER_COUNT = {1: "single", 2: "double"}
_PAPER_ARR = {
    "side_by_side": "buttons side-by-side",
    "stacked": "buttons stacked vertically",
    "single": "none",
}
_PAPER_SYM = {
    "top_bottom": "top/bot push",
    "left_right": "left/right push",
    "center": "center push",
    "none": "no symbols present",
}


def _catalogue() -> list[SwitchAffordance]:
    """The simulator's switch models (fallback: a fixed list) plus a few extra combinations."""
    base: list[SwitchAffordance] = []
    try:
        from spotlight.sim._catalog import SWITCH_MODELS, model_affordance

        for name in SWITCH_MODELS:
            m = model_affordance(name)
            base.append(
                SwitchAffordance(
                    switch_type=m.switch_type,
                    button_count=m.button_count,
                    arrangement=m.arrangement,
                    symbol_hint=m.symbol_hint,
                )
            )  # type: ignore[arg-type]
    except (ImportError, AttributeError, TypeError):
        pass
    extra = [
        ("rocker", 2, "side_by_side", "top_bottom"),
        ("push_button", 2, "stacked", "left_right"),
        ("rocker", 3, "side_by_side", "none"),
        ("toggle", 2, "side_by_side", "none"),
        ("push_button", 1, "single", "left_right"),
        ("rotary", 1, "single", "none"),
    ]
    for t, n, a, s in extra:
        base.append(SwitchAffordance(switch_type=t, button_count=n, arrangement=a, symbol_hint=s))  # type: ignore[arg-type]
    return list(dict.fromkeys(base))


def _phrasings(
    aff: SwitchAffordance, rng: np.random.Generator, n_prose: int
) -> list[tuple[str, str]]:
    d = aff.model_dump()
    out = [
        ("json", json.dumps(d)),
        ("fenced_json", f"Here you go:\n```json\n{json.dumps(d, indent=2)}\n```"),
    ]
    out.append(("key_value", "\n".join(f"{k.replace('_', ' ')}: {v}" for k, v in d.items())))
    if aff.switch_type in _PAPER_TYPE and aff.button_count in _PAPER_COUNT:
        arr = _PAPER_ARR.get(aff.arrangement)
        if arr is not None:
            out.append(
                (
                    "paper_comma",
                    ", ".join(
                        [
                            _PAPER_TYPE[aff.switch_type],
                            _PAPER_COUNT[aff.button_count],
                            arr,
                            _PAPER_SYM[aff.symbol_hint],
                        ]
                    ),
                )
            )
    templates = [
        "It's a {type} with {count} {noun} {arr}, {sym}.",
        "I can see {count} {noun} {arr} on a {type}; {sym}.",
        "This looks like a {type}: {count} {noun}, {arr}. It is {sym_plain}.",
        "{Count} {noun} {arr} ({type}), {sym}.",
    ]
    for _ in range(n_prose):
        t = str(rng.choice(templates))
        count = str(rng.choice(_COUNT_WORDS[aff.button_count]))
        noun = _NOUN[aff.switch_type] if aff.button_count > 1 else _NOUN[aff.switch_type][:-1]
        arr = (
            str(rng.choice(_ARR_WORDS[aff.arrangement]))
            if aff.arrangement != "single"
            else "on the plate"
        )
        sym = str(rng.choice(_SYM_WORDS[aff.symbol_hint]))
        text = t.format(
            type=rng.choice(_TYPE_WORDS[aff.switch_type]),
            count=count,
            Count=count.capitalize(),
            noun=noun,
            arr=arr,
            sym=sym,
            sym_plain=sym,
        )
        out.append(("prose", text))
    return out


def bench_parser(rng: np.random.Generator, n_prose: int) -> dict[str, Any]:
    rows: dict[str, dict[str, int]] = {}
    wrong_examples: list[str] = []
    refused_examples: list[str] = []
    n = 0
    t0 = time.perf_counter()
    for aff in _catalogue():
        for fmt, text in _phrasings(aff, rng, n_prose):
            r = rows.setdefault(fmt, {"n": 0, "correct": 0, "refused": 0, "wrong": 0})
            r["n"] += 1
            n += 1
            try:
                got = parse_affordance(text)
            except VLMResponseError:
                r["refused"] += 1
                if len(refused_examples) < 8:
                    refused_examples.append(text)
                continue
            if got == aff:
                r["correct"] += 1
            else:
                r["wrong"] += 1
                if len(wrong_examples) < 8:
                    wrong_examples.append(f"{text!r} -> {got.describe()} (truth {aff.describe()})")
    per_parse_us = (time.perf_counter() - t0) / max(n, 1) * 1e6
    table = [{"format": k, **v, "correct_rate": v["correct"] / v["n"]} for k, v in rows.items()]
    print_table(table, title="1. parser coverage (generated phrasings)")
    print(
        f"   mean parse time {per_parse_us:.0f} µs per answer; wrong examples: {wrong_examples[:3]}"
    )
    return {
        "by_format": table,
        "mean_parse_us": per_parse_us,
        "wrong_examples": wrong_examples,
        "refused_examples": refused_examples,
    }


# -- 2. photometric pre-check vs the simulator --------------------------------------------------
def _lamp_views(
    world: Any, K: Any, rng: np.random.Generator, per_lamp: int
) -> list[tuple[int, Any, BBox]]:
    from spotlight import sim

    views = []
    for li, lamp in enumerate(world.lamps):
        p = np.asarray(lamp.position, dtype=float)
        found, tries = 0, 0
        while found < per_lamp and tries < 60:
            tries += 1
            ang = rng.uniform(0, 2 * np.pi)
            dist = rng.uniform(1.0, 2.2)
            eye = p + np.array([np.cos(ang) * dist, np.sin(ang) * dist, 0.0])
            eye[2] = rng.uniform(1.2, 1.6)
            T = look_at(eye, p + rng.normal(0, 0.05, 3))
            out = sim.render(world, T, K, rng=np.random.default_rng(0))
            pc = out.frame.T_world_camera.inverse().apply(p[None])[0]
            if pc[2] <= 0.2:
                continue
            u, v = K.project(pc[None])[0]
            if not (10 <= u < K.width - 10 and 10 <= v < K.height - 10):
                continue
            z = out.frame.depth[int(v), int(u)]
            if not (abs(float(z) - pc[2]) < lamp.shade_radius + 0.15):
                continue  # occluded or camera inside a wall
            r_px = 1.6 * lamp.shade_radius * K.fx / pc[2]
            views.append((li, T, BBox(u - r_px, v - r_px, u + r_px, v + r_px)))
            found += 1
    return views


def bench_photometric(
    rng: np.random.Generator, per_lamp: int, thresholds: list[float]
) -> dict[str, Any]:
    from spotlight import sim

    world = sim.make_world("apartment", seed=0)
    K = sim.default_intrinsics(320, 240)
    views = _lamp_views(world, K, rng, per_lamp)
    samples: list[
        tuple[bool, int, Any, Any, BBox]
    ] = []  # (changed, true direction, before, after, box)
    t0 = time.perf_counter()
    for li, T, box in views:
        for change in (True, False):
            w = world  # mutate lamp states in place (the world caches its ray-casting scene)
            for lp in w.lamps:
                lp.state = False
            start_on = bool(rng.integers(0, 2))
            w.lamps[li].state = start_on
            others = [j for j in range(len(w.lamps)) if j != li]
            if not change and others:  # another lamp elsewhere switches: must not count
                j = int(rng.choice(others))
                w.lamps[j].state = not w.lamps[j].state
            before = sim.render(
                w, T, K, rng=np.random.default_rng(int(rng.integers(1 << 30)))
            ).frame.rgb
            if change:
                w.lamps[li].state = not start_on
            after = sim.render(
                w, T, K, rng=np.random.default_rng(int(rng.integers(1 << 30)))
            ).frame.rgb
            samples.append((change, (-1 if start_on else 1) if change else 0, before, after, box))
    render_s = time.perf_counter() - t0
    rows = []
    for compensate in (True, False):
        for thr in thresholds:
            tp = fn = tn = fp = 0
            for changed, _, b, a, box in samples:
                # without compensation: the same region statistic with the exposure gain fixed to 1
                r = (
                    photometric_change(b, a, box, threshold=thr)
                    if compensate
                    else _uncompensated(b, a, box, thr)
                )
                if changed:
                    tp += r.changed
                    fn += not r.changed
                else:
                    tn += not r.changed
                    fp += r.changed
            n_change = tp + fn
            n_same = tn + fp
            rows.append(
                {
                    "compensated": compensate,
                    "threshold": thr,
                    "skip_rate_no_change": tn / max(n_same, 1),
                    "missed_change_rate": fn / max(n_change, 1),
                    "n_change": n_change,
                    "n_no_change": n_same,
                }
            )
    # direction of the detected changes at the default threshold (compensated)
    detected = [(d, photometric_change(b, a, box)) for c, d, b, a, box in samples if c]
    dir_ok = sum(1 for d, r in detected if r.changed and r.direction == d)
    n_detected = sum(1 for _, r in detected if r.changed)
    cost = time_call(
        lambda: photometric_change(samples[0][2], samples[0][3], samples[0][4]), repeats=30
    )
    print_table(
        rows,
        title=f"2. photometric pre-check on {len(samples)} rendered lamp pairs ({len(views)} views, 320x240)",
    )
    print(
        f"   pre-check cost: median {cost['median_ms']:.2f} ms per pair (vs a VLM call: ~1-10 s); renders took {render_s:.1f} s"
    )
    return {
        "rows": rows,
        "n_views": len(views),
        "n_pairs": len(samples),
        "cost_ms": cost,
        "direction_correct": dir_ok,
        "n_detected_changes": n_detected,
    }


def _uncompensated(b: Any, a: Any, box: BBox, thr: float) -> Any:
    from spotlight.affordance._predict import PhotometricChange

    H, W = b.shape[:2]
    r = box.clip(W, H)
    sl = (slice(int(r.y1), int(np.ceil(r.y2))), slice(int(r.x1), int(np.ceil(r.x2))))
    wts = np.array([0.299, 0.587, 0.114])
    yb = (b[sl].astype(float) / 255) @ wts
    ya = (a[sl].astype(float) / 255) @ wts
    d = ya - yb
    delta = float(d.mean())
    frac = float(np.mean(np.abs(d) > 0.1))
    return PhotometricChange(delta, frac, 1.0, abs(delta) >= thr or frac >= thr)


# -- 3. client costs against a loopback stub ---------------------------------------------------
class _Stub:
    def __init__(self, delay_s: float) -> None:
        answer = json.dumps(
            {
                "choices": [
                    {
                        "index": 0,
                        "finish_reason": "stop",
                        "message": {"role": "assistant", "content": "ok"},
                    }
                ]
            }
        ).encode()

        class H(BaseHTTPRequestHandler):
            protocol_version = "HTTP/1.1"

            def log_message(self, *a: Any) -> None:
                pass

            def do_POST(self) -> None:
                self.rfile.read(int(self.headers.get("Content-Length", "0")))
                time.sleep(delay_s)
                self.send_response(200)
                self.send_header("Content-Type", "application/json")
                self.send_header("Content-Length", str(len(answer)))
                self.end_headers()
                self.wfile.write(answer)

        class S(ThreadingHTTPServer):
            daemon_threads = True

        self.httpd = S(("127.0.0.1", 0), H)
        self.url = f"http://127.0.0.1:{self.httpd.server_address[1]}/v1"
        self.t = threading.Thread(
            target=self.httpd.serve_forever, kwargs={"poll_interval": 0.01}, daemon=True
        )
        self.t.start()

    def close(self) -> None:
        self.httpd.shutdown()
        self.httpd.server_close()


def bench_client(rng: np.random.Generator, n_requests: int) -> dict[str, Any]:
    crop = rng.integers(0, 256, size=(180, 240, 3), dtype=np.uint8)
    small = resize_long_side(crop, 512)
    enc = {
        fmt: time_call(lambda f=fmt: encode_image(small, image_format=f), repeats=20)
        for fmt in ("png", "jpeg")
    }
    sizes = {fmt: len(encode_image(small, image_format=fmt)[1]) for fmt in ("png", "jpeg")}
    stub = _Stub(0.05)
    try:
        reqs = [VLMRequest("describe", [crop])] * n_requests
        out: dict[str, float] = {}
        for conc in (1, 4):
            with OpenAICompatibleClient(
                base_url=stub.url,
                model="m",
                api_key="k",
                config=VLMClientConfig(max_concurrency=conc),
            ) as c:
                c.complete("warm", [crop])
                t0 = time.perf_counter()
                c.complete_many(reqs)
                out[f"wall_s_c{conc}"] = time.perf_counter() - t0
    finally:
        stub.close()
    ratio = out["wall_s_c1"] / out["wall_s_c4"]
    rows = [
        {"what": "encode 512px PNG", "median_ms": enc["png"]["median_ms"], "bytes": sizes["png"]},
        {
            "what": "encode 512px JPEG",
            "median_ms": enc["jpeg"]["median_ms"],
            "bytes": sizes["jpeg"],
        },
        {
            "what": f"{n_requests} requests, 1 in flight (50 ms server)",
            "median_ms": out["wall_s_c1"] * 1e3,
            "bytes": "",
        },
        {
            "what": f"{n_requests} requests, 4 in flight",
            "median_ms": out["wall_s_c4"] * 1e3,
            "bytes": "",
        },
    ]
    print_table(rows, title=f"3. client (speed-up with 4 in flight: {ratio:.2f}x)")
    return {"encode": enc, "bytes": sizes, **out, "concurrency_speedup": ratio}


# -- 4. SimulatedVLM end to end ------------------------------------------------------------------
def bench_simulated_vlm() -> dict[str, Any]:
    try:
        from spotlight import sim
        from spotlight.sim._catalog import model_affordance

        SimulatedVLM = sim.SimulatedVLM
    except (ImportError, AttributeError):
        print("\n4. SimulatedVLM: not available in spotlight.sim yet; skipped")
        return {"available": False}
    from spotlight.affordance import AffordanceConfig, crop_image, predict_affordance

    world = sim.make_world("test_rig", seed=0)
    vlm = SimulatedVLM(world, seed=0)
    K = sim.default_intrinsics()
    rows = []
    for variant, structured in (("default", True), ("default", False), ("paper", False)):
        ok = refused = wrong = 0
        for el in world.switches:
            T = sim.look_at_element(world, el.element_id, distance=0.5)
            out = sim.render(world, T, K, rng=np.random.default_rng(1))
            truth = [t for t in out.truth if t.element_id == el.element_id]
            if not truth:
                continue
            crop = crop_image(out.frame.rgb, truth[0].bbox, margin=0.1)
            m = model_affordance(el.model)
            expect = SwitchAffordance(
                switch_type=m.switch_type,
                button_count=m.button_count,
                arrangement=m.arrangement,
                symbol_hint=m.symbol_hint,
            )  # type: ignore[arg-type]
            try:
                cfg = AffordanceConfig(variant=variant, structured=structured)  # type: ignore[arg-type]
                got = predict_affordance(vlm, crop, config=cfg).affordance
            except VLMResponseError:
                refused += 1
                continue
            ok += got == expect
            wrong += got != expect
        rows.append(
            {
                "variant": variant,
                "structured": structured,
                "correct": ok,
                "refused": refused,
                "wrong": wrong,
            }
        )
    print_table(rows, title="4. predict_affordance with SimulatedVLM on test-rig crops")
    return {"available": True, "rows": rows}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smaller sample sizes")
    args, _ = ap.parse_known_args(argv)
    rng = np.random.default_rng(0)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    print(f"load average (1 min) at start: {load}")
    figures: dict[str, Any] = {"loadavg_start": load, "quick": args.quick}
    figures["parser"] = bench_parser(rng, n_prose=6 if args.quick else 20)
    figures["photometric"] = bench_photometric(
        rng, per_lamp=2 if args.quick else 5, thresholds=[0.01, 0.02, 0.03, 0.05, 0.08]
    )
    figures["client"] = bench_client(rng, n_requests=8 if args.quick else 16)
    try:
        figures["simulated_vlm"] = bench_simulated_vlm()
    except Exception as exc:  # report, do not hide  # noqa: BLE001
        print(f"\n4. SimulatedVLM benchmark failed: {type(exc).__name__}: {exc}")
        figures["simulated_vlm"] = {"available": True, "error": f"{type(exc).__name__}: {exc}"}
    figures["machine"] = machine_info()
    path = write_result("affordance", figures)
    print(f"\nwrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
