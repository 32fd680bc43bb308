"""The distilled allocator: dataset, training, export, runtimes, shipped models (DESIGN §6)."""

from __future__ import annotations

import json
import pickle
import shutil

import numpy as np
import pytest
import torch

from tiltbench.allocators import make_allocator
from tiltbench.allocators.neural import load_model, model_files, shipped_model_path
from tiltbench.training.dataset import Dataset, generate
from tiltbench.training.distill import TrainConfig, export, export_onnx, train
from tiltbench.training.sampling import sample
from tiltbench.vehicles import make_vehicle

VEHICLES = ("pvtol", "quadplane", "tiltrotor")


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """A tiny PVTOL dataset, a network trained on it and its exported files."""
    root = tmp_path_factory.mktemp("neural")
    ds = generate("pvtol", 600, seed=3, workdir=root / "chunks", chunk_size=200)
    cfg = TrainConfig(hidden=(32, 32), epochs=150, patience=150, batch_size=32, seed=1)
    result = train(ds, cfg)
    path = export(result.net, ds, root / "model")
    return ds, result, path


def test_tiny_dataset_trains_and_loss_falls_tenfold(tiny):
    ds, result, _ = tiny
    assert ds.meta["n_samples"] == 600 and ds.meta["vehicle"] == "pvtol"
    assert min(result.history["val"]) < result.history["initial"][0] / 10


def test_export_import_is_exact(tiny):
    _, result, path = tiny
    rt = load_model(path, make_vehicle("pvtol"))
    state = torch.load(model_files(path, json.loads(path.read_text()))["pt"][0])
    for k, layer in enumerate(result.net.layers):
        np.testing.assert_array_equal(rt.weights[k], layer.weight.detach().numpy().T)
        np.testing.assert_array_equal(rt.biases[k], layer.bias.detach().numpy())
        assert torch.equal(state[f"layers.{k}.weight"], layer.weight.detach())


def test_numpy_and_numba_runtimes_equal_torch(tiny):
    ds, result, path = tiny
    rt = load_model(path)
    with torch.no_grad():
        ref = result.net(torch.as_tensor(ds.target), torch.as_tensor(ds.u0),
                         torch.as_tensor(ds.x[:, rt.features])).numpy()
    np.testing.assert_allclose(rt(ds.target, ds.u0, ds.x), ref, atol=1e-6, rtol=0)
    for i in range(0, 600, 60):
        np.testing.assert_allclose(rt.one(ds.target[i], ds.u0[i], ds.x[i]), ref[i], atol=1e-9)


def test_onnx_export_matches_torch(tiny, tmp_path):
    ort = pytest.importorskip("onnxruntime")
    ds, result, _ = tiny
    path = export_onnx(result.net, tmp_path / "model")
    sess = ort.InferenceSession(str(path))
    feeds = {"target": ds.target[:50], "u0": ds.u0[:50], "features": ds.x[:50, []]}
    names = [i.name for i in sess.get_inputs()]
    (out,) = sess.run(None, dict(zip(names, feeds.values(), strict=True)))
    with torch.no_grad():
        ref = result.net(*(torch.as_tensor(v) for v in feeds.values())).numpy()
    np.testing.assert_allclose(out, ref, atol=1e-9)


def test_bad_model_files_raise(tiny, tmp_path):
    _, _, path = tiny
    files = model_files(path, json.loads(path.read_text()))
    for p, _ in files.values():
        shutil.copy(p, tmp_path / p.name)
    good = tmp_path / "m.json"
    shutil.copy(path, good)
    load_model(good, make_vehicle("pvtol"))
    with pytest.raises(ValueError, match="trained for the pvtol"):
        load_model(good, make_vehicle("quadplane"))
    with pytest.raises(ValueError, match="other pvtol parameters"):
        load_model(good, make_vehicle("pvtol").replace(I_yy=1.0))
    npz = tmp_path / files["npz"][0].name
    npz.write_bytes(npz.read_bytes()[:-100])  # truncated
    with pytest.raises(ValueError, match="corrupted or truncated"):
        load_model(good)
    good.write_text("{not json")
    with pytest.raises(ValueError, match="cannot read"):
        load_model(good)
    with pytest.raises(ValueError, match="not a readable"):
        Dataset.load(npz)


def test_resumed_generation_gives_the_same_file(tmp_path):
    whole = generate("tiltrotor", 30, seed=5, workdir=tmp_path / "a", chunk_size=10)
    with pytest.raises(InterruptedError):
        generate("tiltrotor", 30, seed=5, workdir=tmp_path / "b", chunk_size=10, max_chunks=1)
    resumed = generate("tiltrotor", 30, seed=5, workdir=tmp_path / "b", chunk_size=10, jobs=2)
    assert resumed.meta["content_hash"] == whole.meta["content_hash"]
    whole.save(tmp_path / "a.npz")
    resumed.save(tmp_path / "b.npz")
    assert Dataset.load(tmp_path / "a.npz").meta == Dataset.load(tmp_path / "b.npz").meta
    assert whole.meta["n_teacher_failed"] == int((~whole.teacher_ok).sum())


def test_allocator_statuses_fallback_and_pickle(tiny):
    ds, _, path = tiny
    veh = make_vehicle("pvtol")
    alloc = make_allocator("neural", veh, model=str(path))
    res = alloc.allocate(ds.target[0], u0=ds.u0[0], x=ds.x[0], dt=0.005)
    assert res.status == "approximate"
    assert np.all(res.u >= res.lower) and np.all(res.u <= res.upper)
    far = ds.target[0] + 10.0  # far outside the training demands
    out = alloc.allocate(far, u0=ds.u0[0], x=ds.x[0])
    assert out.status == "out_of_range" and "wls" in out.message
    wls = make_allocator("wls", veh).allocate(far, u0=ds.u0[0], x=ds.x[0])
    np.testing.assert_allclose(out.u, wls.u)
    raw = make_allocator("neural", veh, model=str(path), fallback=None).allocate(
        far, u0=ds.u0[0], x=ds.x[0])
    assert raw.status == "out_of_range" and np.all(np.isfinite(raw.u))
    with pytest.raises(ValueError, match="v"):
        alloc.allocate(np.array([np.nan, 0.0]), u0=ds.u0[0])
    clone = pickle.loads(pickle.dumps(alloc))
    np.testing.assert_array_equal(clone.allocate(ds.target[1], u0=ds.u0[1]).u,
                                  alloc.allocate(ds.target[1], u0=ds.u0[1]).u)


def test_refined_variant_lowers_the_cost(tiny):
    from tiltbench.training.dataset import eq9_costs, teacher

    ds, _, path = tiny
    veh = make_vehicle("pvtol")
    net = make_allocator("neural", veh, model=str(path), project=0)
    ref = make_allocator("neural_refined", veh, model=str(path), iterations=2)
    idx = slice(0, 40)
    u_net = np.array([net.allocate(t, u0=u).u for t, u in zip(ds.target[idx], ds.u0[idx],
                                                               strict=True)])
    res = [ref.allocate(t, u0=u) for t, u in zip(ds.target[idx], ds.u0[idx], strict=True)]
    u_ref = np.array([r.u for r in res])
    a = teacher(veh)
    c_net = eq9_costs(a, ds.x[idx], ds.u0[idx], ds.target[idx], u_net)
    c_ref = eq9_costs(a, ds.x[idx], ds.u0[idx], ds.target[idx], u_ref)
    assert np.median(c_ref) < np.median(c_net)
    assert all(r.iterations >= 2 for r in res)
    with pytest.raises(ValueError, match="iterations"):
        make_allocator("neural_refined", veh, model=str(path), iterations=0)


@pytest.mark.parametrize("name", VEHICLES)
def test_shipped_models_load_and_meet_the_bounds(name):
    veh = make_vehicle(name)
    path = shipped_model_path(name)
    meta = json.loads(path.read_text())
    assert path.stat().st_size < 2_000_000
    for key in ("npz", "pt"):
        assert model_files(path, meta)[key][0].stat().st_size < 2_000_000
    rt = load_model(path, veh)
    x, u0, v = sample(veh, np.random.default_rng(11), 500)
    u = rt(v, u0, x)
    assert np.all(np.isfinite(u))
    assert np.all(u >= veh.lower - 1e-12) and np.all(u <= veh.upper + 1e-12)
    alloc = make_allocator("neural", veh)
    for i in range(20):
        r = alloc.allocate(v[i], u0=u0[i], x=x[i], dt=veh.control_dt)
        assert np.all(r.u >= r.lower) and np.all(r.u <= r.upper)
    assert meta["params_hash"] and meta["dataset"]["content_hash"]
