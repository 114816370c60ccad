from __future__ import annotations

import math

import pytest
import torch

from spotlight.detect import build_model
from spotlight.errors import InvalidInputError

# Parameter counts of ultralytics' yolov8{n,s,m,l,x}.yaml at nc=80 (from its model summaries).
PARAMS_NC80 = {"n": 3_157_200, "s": 11_166_560, "m": 25_902_640, "l": 43_691_520, "x": 68_229_648}


@pytest.mark.parametrize("scale", list(PARAMS_NC80), ids=list(PARAMS_NC80))
def test_parameter_count_matches_ultralytics(scale: str) -> None:
    assert build_model(scale, nc=80).num_parameters() == PARAMS_NC80[scale]


def test_state_dict_keys_match_ultralytics_fixture(ultralytics_fixtures) -> None:
    rows = [
        line.rstrip("\n").split("\t")
        for line in (ultralytics_fixtures / "state_dict_keys_yolov8n.txt").read_text().splitlines()
        if line and not line.startswith("#")
    ]
    sd = build_model("n", nc=1).state_dict()
    assert [r[0] for r in rows] == list(sd)
    for key, shape, _dtype in rows:
        assert str(tuple(sd[key].shape)) == shape, key


def test_train_mode_returns_raw_maps_and_eval_decodes() -> None:
    torch.manual_seed(0)
    m = build_model("n", nc=3, width=0.125, depth=0.2)
    assert m.stride.tolist() == [8.0, 16.0, 32.0]
    assert (m.nc, m.reg_max) == (3, 16)
    x = torch.rand(2, 3, 64, 96)
    feats = m.train()(x)
    assert isinstance(feats, list)
    assert [tuple(f.shape) for f in feats] == [(2, 67, 8, 12), (2, 67, 4, 6), (2, 67, 2, 3)]
    with torch.no_grad():
        y = m.eval()(x)
    assert isinstance(y, torch.Tensor)
    assert y.shape == (2, 7, 8 * 12 + 4 * 6 + 2 * 3)
    assert torch.all((y[:, 4:] >= 0) & (y[:, 4:] <= 1))
    assert torch.all(y[:, 2:4] > 0)


def test_smaller_than_n_is_smaller() -> None:
    tiny = build_model("n", nc=1, width=0.125, depth=0.2)
    assert tiny.num_parameters() < build_model("n", nc=1).num_parameters() / 2
    assert tiny.config.scale is None


def test_fuse_keeps_outputs() -> None:
    torch.manual_seed(0)
    m = build_model("n", nc=2).eval()
    # non-trivial BN statistics so the fold is exercised
    for mod in m.modules():
        if isinstance(mod, torch.nn.BatchNorm2d):
            mod.running_mean.uniform_(-0.5, 0.5)
            mod.running_var.uniform_(0.05, 2.0)
    x = torch.rand(1, 3, 64, 64)
    with torch.no_grad():
        ref = m(x)
        out = m.fuse()(x)
    assert m.fused
    assert not any(isinstance(mod, torch.nn.BatchNorm2d) for mod in m.modules())
    assert torch.allclose(out, ref, atol=1e-3, rtol=1e-4)


def test_head_bias_prior() -> None:
    m = build_model("n", nc=1)
    b = m.head.cv3[0][-1].bias
    assert float(b[0].detach()) == pytest.approx(math.log(5 / (640 / 8) ** 2), rel=1e-5)
    assert torch.all(m.head.cv2[0][-1].bias == 1.0)


@pytest.mark.parametrize(
    ("kwargs", "arg"),
    [({"scale": "q"}, "scale"), ({"nc": 0}, "nc"), ({"scale": None}, "scale"), ({"nc": 1.5}, "nc")],
    ids=["bad-scale", "nc0", "none-scale-no-multiples", "float-nc"],
)
def test_build_model_bad_input(kwargs: dict, arg: str) -> None:
    with pytest.raises(InvalidInputError) as err:
        build_model(**kwargs)
    assert err.value.argument == arg


def test_backward_in_train_mode() -> None:
    torch.manual_seed(0)
    m = build_model("n", nc=2, width=0.125, depth=0.2).train()
    feats = m(torch.rand(2, 3, 64, 64))
    loss = sum(f.float().pow(2).mean() for f in feats)
    loss.backward()
    grads = [p.grad for p in m.parameters() if p.requires_grad]
    assert all(g is not None for g in grads)
    assert any(float(g.abs().sum()) > 0 for g in grads)
    assert m.head.dfl.conv.weight.grad is None  # the fixed DFL weights are frozen
    # eval mode with autograd on (e.g. gradients w.r.t. the input) also works
    x = torch.rand(1, 3, 64, 64, requires_grad=True)
    m.eval()(x)[:, 4:].sum().backward()
    assert x.grad is not None
