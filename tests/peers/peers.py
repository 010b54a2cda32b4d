#!/usr/bin/env python3
"""jointpred against the official Python peers: pyarrow (Apache Arrow's Parquet) and the av2
devkit (Argoverse 2's scenario loader, submission reader and metric functions).

    peers.py CASE --bin path/to/jointpred --source-dir REPO [--shared-dir DIR]

CASE is one of the functions named case_* below. Exit 0: passed; 1: failed (the first differing
value is printed); 77: skipped (a peer is not installed, or the shared data is absent for a case
that needs it). scripts/setup installs the peers into <build>/venv (tests/peers/requirements.txt);
ctest runs each case with that interpreter (tests/peers/CMakeLists.txt).
"""

import argparse
import csv
import io
import json
import math
import os
import pathlib
import subprocess
import sys
import tempfile

SKIP = 77

try:
    import numpy as np
    import pyarrow as pa
    import pyarrow.parquet as pq
except ImportError as error:  # the peers are not installed: skip, do not fail
    print(f"skipped: {error} (scripts/setup installs the peers into <build>/venv)")
    sys.exit(SKIP)


class Failure(Exception):
    pass


class Skip(Exception):
    """A case whose peer or data is not here (exit code 77: ctest reports it skipped)."""


def check(condition, message):
    if not condition:
        raise Failure(message)


class Binary:
    def __init__(self, path):
        self.path = path

    def run(self, *args):
        result = subprocess.run([self.path, "--log-level", "warn", *map(str, args)],
                                capture_output=True, text=True)
        if result.returncode != 0:
            raise Failure(f"jointpred {' '.join(map(str, args))} failed ({result.returncode}): "
                          f"{result.stderr.strip()}")
        return result.stdout

    def cat(self, parquet_file):
        """The file as jointpred's reader decodes it: header and rows of strings."""
        rows = list(csv.reader(io.StringIO(self.run("parquet-cat", parquet_file), newline="")))
        return rows[0], rows[1:]


# ---- comparing a pyarrow value with jointpred's CSV text (io/csv_format.h) ----------------------

def same_scalar(arrow_type, value, text):
    """Whether `text`, jointpred's CSV rendering of one value, is exactly `value`."""
    if value is None:
        return text == ""
    if pa.types.is_boolean(arrow_type):
        return text == ("true" if value else "false")
    if pa.types.is_integer(arrow_type):
        return text != "" and int(text) == value
    if pa.types.is_float64(arrow_type):
        if math.isnan(value):
            return text.lower() == "nan"
        return text != "" and float(text) == value  # %.17g round-trips exactly
    if pa.types.is_float32(arrow_type):
        if math.isnan(value):
            return text.lower() == "nan"
        return text != "" and np.float32(float(text)) == np.float32(value)  # %.9g
    if pa.types.is_string(arrow_type) or pa.types.is_large_string(arrow_type):
        return text == value
    raise Failure(f"no comparison for Arrow type {arrow_type}")


def same_cell(arrow_type, value, text):
    if pa.types.is_list(arrow_type) or pa.types.is_large_list(arrow_type):
        if value is None:
            return text == ""
        if not (text.startswith("[") and text.endswith("]")):
            return False
        items = text[1:-1].split(";") if len(text) > 2 else []
        return len(items) == len(value) and all(
            same_scalar(arrow_type.value_type, v, t) for v, t in zip(value, items))
    return same_scalar(arrow_type, value, text)


def compare_file(binary, path):
    """pyarrow's and jointpred's readings of one Parquet file agree on every cell."""
    table = pq.read_table(path)
    header, rows = binary.cat(path)
    check(header == table.column_names, f"{path}: columns {header} vs pyarrow {table.column_names}")
    check(len(rows) == table.num_rows, f"{path}: {len(rows)} rows vs pyarrow {table.num_rows}")
    for c, name in enumerate(table.column_names):
        arrow_type = table.schema.field(name).type
        for r, value in enumerate(table.column(name).to_pylist()):
            if not same_cell(arrow_type, value, rows[r][c]):
                raise Failure(f"{path}: row {r} column {name}: jointpred '{rows[r][c]}' vs "
                              f"pyarrow {value!r}")
    return table.num_rows


# ---- data the cases share ----------------------------------------------------------------------

def synth(binary, out, scenarios, preset="default", seed=5):
    binary.run("synth", "--out", out, "--scenarios", scenarios, "--seed", seed, "--preset", preset,
               "--splits", "train=0.5,val=0.5", "--quiet")
    return pathlib.Path(out)


def tiny_model(binary, source_dir, data, run_dir):
    """A SIMPL trained for one epoch: its worlds are arbitrary but distinct, enough to compare
    readers and metrics."""
    binary.run("train", "--config", pathlib.Path(source_dir) / "configs" / "simpl_small.yaml",
               "--data", data, "--out", run_dir, "--threads", "1",
               "--set", "run.epochs=1", "--set", "data.max_train_scenes=8",
               "--set", "model.d_embed=16", "--set", "model.n_scene_layer=1",
               "--set", "model.n_scene_head=2", "--set", "run.batch_size=4")
    return pathlib.Path(run_dir) / "last.ckpt"


def scenario_files(root):
    return sorted(pathlib.Path(root).rglob("scenario_*.parquet"))


# ---- cases ---------------------------------------------------------------------------------------

def case_pyarrow_reads_scenarios(args, work):
    """Every scenario file jointpred writes (both presets) reads in pyarrow with the values
    jointpred's own reader sees, and av2's scenario loader loads it."""
    from av2.datasets.motion_forecasting import scenario_serialization
    files = 0
    for preset in ("default", "interaction"):
        data = synth(args.binary, work / preset, 4, preset)
        for path in scenario_files(data):
            rows = compare_file(args.binary, path)
            scenario = scenario_serialization.load_argoverse_scenario_parquet(path)
            table = pq.read_table(path)
            check(scenario.scenario_id == table.column("scenario_id")[0].as_py(),
                  f"{path}: av2 reads scenario id {scenario.scenario_id}")
            check(len(scenario.tracks) == len(set(table.column("track_id").to_pylist())),
                  f"{path}: av2 reads {len(scenario.tracks)} tracks")
            check(sum(len(t.object_states) for t in scenario.tracks) == rows,
                  f"{path}: av2 reads another number of object states than {rows}")
            check(scenario.focal_track_id == table.column("focal_track_id")[0].as_py(),
                  f"{path}: av2's focal track {scenario.focal_track_id}")
            files += 1
    print(f"{files} scenario files: pyarrow and av2 read what jointpred wrote")
    if args.shared_dir is not None:
        real = scenario_files(pathlib.Path(args.shared_dir) / "data" / "av2")
        for path in real:
            compare_file(args.binary, path)
        print(f"{len(real)} real AV2 scenario files: jointpred reads what pyarrow reads")


def forecasts_and_submissions(args, work):
    data = synth(args.binary, work / "data", 8)
    ckpt = tiny_model(args.binary, args.source_dir, data, work / "run")
    out = {}
    for kind in ("multi", "single"):
        preds = work / f"{kind}.json"
        args.binary.run("predict", "--checkpoint", ckpt, "--data", data / "val", "--out", preds,
                        "--submission", kind, "--threads", "1",
                        *(["--worlds", "naive"] if kind == "single" else []))
        out[kind] = (json.loads(preds.read_text()), work / f"{kind}.parquet")
    return data, ckpt, out


def check_submission(binary, kind, forecasts, parquet):
    """pyarrow reads the submission file cell for cell; av2's own reader loads it with
    jointpred's worlds, probabilities and tracks, every track's worlds in the same order."""
    from av2.datasets.motion_forecasting.eval.submission import ChallengeSubmission
    compare_file(binary, parquet)
    submission = ChallengeSubmission.from_parquet(parquet)
    check(set(submission.predictions) == {f["scenario_id"] for f in forecasts},
          f"{kind}: av2 reads other scenarios")
    for f in forecasts:
        probs, tracks = submission.predictions[f["scenario_id"]]
        expected_tracks = f["track_ids"] if kind != "single" else f["track_ids"][:1]
        check(sorted(tracks) == sorted(expected_tracks),
              f"{kind} {f['scenario_id']}: av2 reads tracks {sorted(tracks)}")
        # av2 sorts the rows by descending probability with an unstable sort: equal world
        # probabilities could pair one actor's world k with another's world j.
        check(len(set(f["probs"])) == len(f["probs"]),
              f"{kind} {f['scenario_id']}: equal world probabilities {f['probs']}")
        order = sorted(range(len(f["probs"])), key=lambda k: -f["probs"][k])
        check(np.array_equal(np.asarray(probs), np.asarray(f["probs"])[order]),
              f"{kind} {f['scenario_id']}: probabilities {probs} vs {f['probs']}")
        pred = np.asarray(f["pred"], dtype=np.float64)  # [K, A, T, 2]
        for a, track in enumerate(f["track_ids"]):
            if track not in tracks:
                continue
            got = np.asarray(tracks[track], dtype=np.float64)
            check(got.shape == (len(order), 60, 2), f"{kind}: track {track} shape {got.shape}")
            want = pred[order, a]
            check(np.array_equal(got, want),
                  f"{kind} {f['scenario_id']} track {track}: max difference "
                  f"{np.abs(got - want).max()}")
    print(f"{kind}: av2 read {len(forecasts)} scenarios as jointpred wrote them")


def case_av2_reads_submissions(args, work):
    """The multi-world (recombined SIMPL) and single-agent submissions, through pyarrow and av2."""
    _, _, out = forecasts_and_submissions(args, work)
    for kind, (forecasts, parquet) in out.items():
        check_submission(args.binary, kind, forecasts, parquet)


def case_av2_reads_cvae_submission(args, work):
    """The CVAE's K prior samples are equally likely; their probabilities are made distinct
    (models/cvae/cvae_model.h) so that av2's reader keeps every actor's worlds together."""
    data = synth(args.binary, work / "data", 8)
    args.binary.run("train", "--config", "paper/cvae_small_beta", "--data", data,
                    "--out", work / "run", "--threads", "1",
                    "--set", "run.epochs=1", "--set", "data.max_train_scenes=8",
                    "--set", "model.d_embed=16", "--set", "model.cvae_sft_layers=1",
                    "--set", "model.n_scene_head=2", "--set", "model.latent_dim=4",
                    "--set", "run.batch_size=4")
    preds = work / "cvae.json"
    args.binary.run("predict", "--checkpoint", work / "run" / "last.ckpt", "--data", data / "val",
                    "--out", preds, "--submission", "multi", "--threads", "1")
    check_submission(args.binary, "cvae multi", json.loads(preds.read_text()),
                     work / "cvae.parquet")


def case_av2_reads_experiment_submissions(args, work):
    """`experiment --submissions`: the test split's multi-world submissions of a marginal and a
    generative model (variants a and b, two sampling seeds each), loaded by av2's own reader with
    every test scenario, K worlds of distinct probabilities summing to 1, 60 steps per track."""
    from av2.datasets.motion_forecasting.eval.submission import ChallengeSubmission
    data = work / "data"
    args.binary.run("synth", "--out", data, "--scenarios", 20, "--seed", 5,
                    "--splits", "train=0.4,val=0.4,test=0.2", "--quiet")
    test_ids = {path.parent.name for path in scenario_files(data / "test")}
    check(len(test_ids) == 4, f"synth wrote {len(test_ids)} test scenarios")
    subs = work / "subs"
    args.binary.run("experiment", "--models", "marginal_recombination,cvae_small_beta",
                    "--configs", pathlib.Path(args.source_dir) / "configs" / "paper",
                    "--data", data, "--out", work / "out", "--submissions", subs,
                    "--threads", "1", "--sample-repeats", "2", "--timing-repeats", "1",
                    "--set", "model.d_embed=16", "--set", "model.n_scene_layer=1",
                    "--set", "model.n_scene_head=2", "--set", "model.cvae_sft_layers=1",
                    "--set", "model.latent_dim=4", "--set", "run.batch_size=4",
                    "--set", "run.epochs=1", "--set", "data.max_train_scenes=8")
    files = sorted(subs.glob("*.parquet"))
    check([f.name for f in files] == sorted(
        ["marginal_recombination.parquet"] +
        [f"cvae_small_beta_{v}_seed{s}.parquet" for v in "ab" for s in (0, 1)]),
        f"submission files {[f.name for f in files]}")
    for parquet in files:
        compare_file(args.binary, parquet)
        submission = ChallengeSubmission.from_parquet(parquet)
        check(set(submission.predictions) == test_ids,
              f"{parquet.name}: av2 reads scenarios {sorted(submission.predictions)}")
        for scenario_id, (probs, tracks) in submission.predictions.items():
            probs = np.asarray(probs)
            check(len(probs) == 6 and len(set(probs.tolist())) == 6 and
                  abs(probs.sum() - 1.0) < 1e-6,
                  f"{parquet.name} {scenario_id}: probabilities {probs}")
            for track, trajectories in tracks.items():
                check(np.asarray(trajectories).shape == (6, 60, 2),
                      f"{parquet.name} {scenario_id} {track}: shape "
                      f"{np.asarray(trajectories).shape}")
    print(f"av2 read {len(files)} experiment submissions of the {len(test_ids)} test scenarios")


def case_torch_loads_exports(args, work):
    """`jointpred export`, read by PyTorch itself (torch.load with weights_only=True, the default
    of current torch): the reference checkpoint written back in its own format equals the
    original tensor for tensor, and its Adam state loads into torch.optim.Adam and steps; a
    jointpred SIMPL trained one step from it keeps the reference's names and shapes with its
    new weights and Adam moments; a Multi-MLP's state dict holds what its checkpoint holds."""
    try:
        import torch
    except ImportError as error:
        print(f"skipped: {error} (the wheel's build, JP_TORCH=pip scripts/setup, has torch)")
        raise Skip()
    if args.shared_dir is None:
        print("skipped: no reference data (JP_SHARED_DIR)")
        raise Skip()
    golden = pathlib.Path(args.shared_dir) / "golden" / "simpl_av2_random_seed0.ckpt"
    load = lambda path: torch.load(path, map_location="cpu", weights_only=True)
    reference = load(golden)
    args.binary.run("export", "--checkpoint", golden, "--format", "simpl-ckpt",
                    "--out", work / "simpl.ckpt")
    exported = load(work / "simpl.ckpt")
    check(set(exported) == {"epoch", "state_dict", "opt_state"}, f"keys {sorted(exported)}")
    check(list(exported["state_dict"]) == list(reference["state_dict"]), "parameter names")
    for name, tensor in reference["state_dict"].items():
        got = exported["state_dict"][name]
        check(got.dtype == tensor.dtype and torch.equal(got, tensor), f"{name} differs")
    for index, state in reference["opt_state"]["state"].items():
        got = exported["opt_state"]["state"][index]
        check(torch.equal(got["exp_avg"], state["exp_avg"]) and
              torch.equal(got["exp_avg_sq"], state["exp_avg_sq"]) and
              float(got["step"]) == float(state["step"]), f"Adam state {index} differs")
    params = [torch.nn.Parameter(t.clone()) for t in exported["state_dict"].values()]
    adam = torch.optim.Adam(params)
    adam.load_state_dict(exported["opt_state"])
    for p in params:
        p.grad = torch.ones_like(p)
    adam.step()
    check(len(adam.state) == len(params), "Adam did not step every parameter")

    # One step of jointpred's trainer from the golden weights, exported again.
    tree = work / "tree" / "train"
    tree.mkdir(parents=True)
    scene = sorted((pathlib.Path(args.shared_dir) / "data" / "av2").iterdir())[0]
    (tree / scene.name).symlink_to(scene)
    args.binary.run("train", "--config", pathlib.Path(args.source_dir) / "configs" / "simpl.yaml",
                    "--init", golden, "--data", work / "tree", "--out", work / "run", "--no-val",
                    "--threads", "1", "--set", "run.epochs=1", "--set", "run.batch_size=1",
                    "--set", "data.augment=false")
    args.binary.run("export", "--checkpoint", work / "run" / "last.ckpt", "--format", "simpl-ckpt",
                    "--out", work / "trained.ckpt")
    trained = load(work / "trained.ckpt")
    ours = load(work / "run" / "last.ckpt")  # jointpred's own checkpoint is a torch archive too
    check(trained["epoch"] == 1, f"epoch {trained['epoch']}")
    check([(k, v.shape) for k, v in trained["state_dict"].items()] ==
          [(k, v.shape) for k, v in reference["state_dict"].items()], "names or shapes differ")
    check(all(torch.equal(trained["state_dict"][k], v) for k, v in ours["model"].items()),
          "exported weights differ from the checkpoint's")
    check(any(not torch.equal(trained["state_dict"][k], v)
              for k, v in reference["state_dict"].items()), "the step changed no weight")
    check(len(trained["opt_state"]["state"]) == 240 and
          all(float(s["step"]) == 1.0 for s in trained["opt_state"]["state"].values()),
          "Adam state of the trained model")

    # Any other model: a plain state dict with its side file.
    data = synth(args.binary, work / "data", 8)
    args.binary.run("train", "--config", "paper/multi_mlp", "--data", data, "--out", work / "mm",
                    "--threads", "1", "--set", "run.epochs=1", "--set", "model.d_embed=16",
                    "--set", "model.n_scene_layer=1", "--set", "model.n_scene_head=2",
                    "--set", "run.batch_size=4", "--set", "data.max_train_scenes=4")
    args.binary.run("export", "--checkpoint", work / "mm" / "last.ckpt", "--format", "state-dict",
                    "--out", work / "mm.pt")
    plain = load(work / "mm.pt")
    side = json.loads((work / "mm.pt.json").read_text())
    mm = load(work / "mm" / "last.ckpt")["model"]
    check([t["name"] for t in side["tensors"]] == list(plain) == list(mm), "state dict names")
    check(all(list(plain[t["name"]].shape) == t["shape"] for t in side["tensors"]), "shapes")
    check(all(torch.equal(plain[k], v) for k, v in mm.items()), "state dict values")
    print(f"torch {torch.__version__} loaded the exports: {len(reference['state_dict'])} reference "
          f"tensors equal, Adam stepped, {len(plain)} Multi-MLP tensors")


def ground_truth(scenario, track_ids):
    """[M, 60, 2] future positions of the tracks from av2's loader; None when one lacks a step."""
    by_id = {t.track_id: t for t in scenario.tracks}
    out = np.zeros((len(track_ids), 60, 2))
    for m, track_id in enumerate(track_ids):
        states = {s.timestep: s.position for s in by_id[track_id].object_states}
        for t in range(60):
            if 50 + t not in states:
                return None
            out[m, t] = states[50 + t]
    return out


def compare_metrics(args, forecasts, data, label):
    """av2's metric functions on jointpred's forecasts, with the ground truth av2's loader reads,
    against `jointpred eval`, per scenario to 1e-9."""
    from av2.datasets.motion_forecasting import scenario_serialization
    from av2.datasets.motion_forecasting.eval import metrics
    with tempfile.TemporaryDirectory() as tmp:
        preds = pathlib.Path(tmp) / "preds.json"
        preds.write_text(json.dumps(forecasts))
        report = pathlib.Path(tmp) / "metrics.json"
        args.binary.run("eval", "--predictions", preds, "--data", data, "--json", report)
        ours = {s["scenario_id"]: s for s in json.loads(report.read_text())["scenarios"]}
    files = {p.parent.name: p for p in scenario_files(data)}
    compared = skipped = 0
    worst = 0.0
    for f in forecasts:
        sid = f["scenario_id"]
        scenario = scenario_serialization.load_argoverse_scenario_parquet(files[sid])
        gt = ground_truth(scenario, f["track_ids"])
        if gt is None:  # jointpred scores at the last valid step, av2's functions at step 60
            skipped += 1
            continue
        pred = np.transpose(np.asarray(f["pred"], dtype=np.float64), (1, 0, 2, 3))  # [M, K, T, 2]
        wfde = metrics.compute_world_fde(pred, gt)
        wade = metrics.compute_world_ade(pred, gt)
        best = int(np.argmin(wfde))
        missed = metrics.compute_world_misses(pred, gt)[:, best]
        collided = metrics.compute_world_collisions(pred)[:, best]
        fde = metrics.compute_fde(pred[0], gt[0])
        ade = metrics.compute_ade(pred[0], gt[0])
        j = int(np.argmin(fde))
        theirs = {"minSFDE": wfde[best], "minSADE": wade[best], "actorMR": missed.mean(),
                  "actorCR": collided.mean(), "minFDE": fde[j], "minADE": ade[j],
                  "MR": float(fde[j] > 2.0), "best_world": best + 1}  # eval counts from 1
        for key, value in theirs.items():
            difference = abs(float(ours[sid][key]) - float(value))
            worst = max(worst, difference)
            check(difference <= 1e-9, f"{label} {sid}: {key} jointpred {ours[sid][key]} vs av2 "
                                      f"{value}")
        compared += 1
    check(compared > 0, f"{label}: no scenario with complete futures to compare")
    print(f"{label}: {compared} scenarios agree with av2's metrics (largest difference {worst:.1e};"
          f" {skipped} with an incomplete future left out)")


def case_av2_metrics(args, work):
    """`jointpred eval` equals av2's own metric functions on synthetic scenes, and on the shared
    real scenes when the shared folder is there."""
    data, ckpt, out = forecasts_and_submissions(args, work)
    compare_metrics(args, out["multi"][0], data / "val", "synthetic val")
    if args.shared_dir is None:
        print("shared folder absent: real scenes not compared")
        return
    real = pathlib.Path(args.shared_dir) / "data" / "av2"
    preds = work / "real.json"
    args.binary.run("predict", "--checkpoint", ckpt, "--data", real, "--out", preds,
                    "--threads", "1")
    compare_metrics(args, json.loads(preds.read_text()), real, "shared real scenes")


def case_jointpred_reads_pyarrow(args, work):
    """jointpred reads what pyarrow writes: dictionary and plain pages, v1 and v2 data pages, four
    codecs, nulls in every column, several row groups and pages."""
    n = 500
    rng = np.random.default_rng(7)
    def nulls(values, every):
        return [None if i % every == 3 else v for i, v in enumerate(values)]
    table = pa.table({
        "flag": pa.array(nulls([bool(i % 3 == 0) for i in range(n)], 11), pa.bool_()),
        "i32": pa.array(nulls([int(v) for v in rng.integers(-2**31, 2**31 - 1, n)], 7), pa.int32()),
        "i64": pa.array(nulls([int(v) for v in rng.integers(-2**62, 2**62, n)], 5), pa.int64()),
        "f32": pa.array(nulls([float(np.float32(v)) for v in rng.normal(0, 1e3, n)], 13),
                        pa.float32()),
        "f64": pa.array(nulls([float(v) for v in rng.normal(0, 1e6, n)], 9), pa.float64()),
        "repeat": pa.array(nulls([f"id_{i % 9}" for i in range(n)], 17), pa.string()),
        "text": pa.array(nulls(["Zürich, \"quoted\"" if i % 4 == 0 else f"row {i}"
                                for i in range(n)], 6), pa.string()),
        "points": pa.array(nulls([[float(i) + 0.25 * k for k in range(i % 6)] for i in range(n)],
                                 8), pa.list_(pa.float64())),
    })
    count = 0
    for dictionary in (True, False):
        for page_version in ("1.0", "2.0"):
            for codec in ("none", "snappy", "zstd", "gzip"):
                path = work / f"pyarrow_{dictionary}_{page_version}_{codec}.parquet"
                pq.write_table(table, path, use_dictionary=dictionary, compression=codec,
                               data_page_version=page_version, row_group_size=120,
                               data_page_size=1024)
                compare_file(args.binary, path)
                count += 1
    print(f"{count} pyarrow files (dictionary/plain x page v1/v2 x none/snappy/zstd/gzip, with "
          f"nulls) read by jointpred as pyarrow reads them")


def main():
    cases = {name[len("case_"):]: fn for name, fn in globals().items() if name.startswith("case_")}
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("case", choices=sorted(cases))
    parser.add_argument("--bin", required=True)
    parser.add_argument("--source-dir", required=True)
    parser.add_argument("--shared-dir", default=None)
    args = parser.parse_args()
    args.binary = Binary(args.bin)
    if args.shared_dir is None:
        default = pathlib.Path(os.environ.get("JP_SHARED_DIR") or
                               pathlib.Path(args.source_dir).resolve().parent / "shared")
        args.shared_dir = default if (default / "data" / "av2").is_dir() else None
    try:
        import av2  # noqa: F401  (every case but the pyarrow one uses it)
    except ImportError as error:
        if args.case != "jointpred_reads_pyarrow":
            print(f"skipped: {error} (scripts/setup installs av2 into <build>/venv)")
            return SKIP
    with tempfile.TemporaryDirectory(prefix="jp-peers-") as tmp:
        try:
            cases[args.case](args, pathlib.Path(tmp))
        except Failure as failure:
            print(f"FAILED: {failure}")
            return 1
        except Skip:
            return SKIP
    return 0


if __name__ == "__main__":
    sys.exit(main())
