# SPDX-License-Identifier: MIT
"""The Python package against the gmf command on the same inputs (issue 18 item 2).

Runs from CTest (Python.Pytest) with PYTHONPATH at BUILD/python, GMF_BINARY the gmf command of the
same build and GMF_SHARED_DIR the ../shared beside the clone (the real pair's tests skip without it).
"""
import json
import os
import subprocess
import threading
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

import gmf

GMF = os.environ.get("GMF_BINARY", "gmf")
SHARED = Path(os.environ.get("GMF_SHARED_DIR", "../shared"))
REAL = SHARED / "data/real/3dmatch_fragments_redkitchen/geotransformer_demo_pair_0_6"


def cli_register(tmp_path, *args):
    out = tmp_path / "cli.json"
    subprocess.run([GMF, "register", *map(str, args), "--json", str(out)], check=True,
                   stdout=subprocess.DEVNULL)
    return json.loads(out.read_text())


@pytest.fixture(scope="session")
def synth_pair(tmp_path_factory):
    """The first 3DMatch-like pair of one generated scene: (src, tgt, T_gt) paths, images beside."""
    root = tmp_path_factory.mktemp("synth")
    subprocess.run([GMF, "synth", "--out", str(root), "--scenes", "1", "--fragments", "4",
                    "--seed", "7", "--train-fraction", "1", "--val-fraction", "0", "--quiet"],
                   check=True, stdout=subprocess.DEVNULL)
    log = next(root.glob("*/benchmarks/3DMatch/*/gt.log"))
    lines = log.read_text().split("\n")
    i, j = (int(v) for v in lines[0].split()[:2])
    T = np.array([[float(v) for v in line.split()] for line in lines[1:5]])
    frag = Path(str(log.parent).replace("benchmarks/3DMatch", "fragments"))
    return frag / f"cloud_bin_{j}", frag / f"cloud_bin_{i}", T


def test_version_and_methods():
    assert gmf.__version__.count(".") == 2
    assert {"ransac", "sc2pcr", "fgr", "svd"} <= set(gmf.methods())
    assert ("pointdsc" in gmf.methods()) == gmf.with_torch


def test_cloud_round_trip_and_arrays(synth_pair, tmp_path):
    src, _, _ = synth_pair
    cloud = gmf.read_point_cloud(f"{src}.ply")
    assert cloud.points.shape == (len(cloud), 3) and cloud.points.dtype == np.float64
    assert len(cloud) > 1000
    assert cloud.colors.shape == (len(cloud), 3)
    assert 0.0 <= cloud.colors.min() and cloud.colors.max() <= 1.0
    gmf.write_point_cloud(tmp_path / "copy.ply", cloud)
    again = gmf.read_point_cloud(tmp_path / "copy.ply")
    np.testing.assert_array_equal(again.points, cloud.points)
    made = gmf.PointCloud(cloud.points.astype(np.float32))
    np.testing.assert_allclose(made.points, cloud.points, atol=1e-6)
    assert made.colors.shape == (0, 3)


@pytest.mark.parametrize("method", ["ransac", "auto"])
def test_register_equals_the_command_on_a_synthetic_pair(synth_pair, tmp_path, method):
    src, tgt, T_gt = synth_pair
    r = gmf.register(gmf.read_point_cloud(f"{src}.ply"), gmf.read_point_cloud(f"{tgt}.ply"),
                     method=method)
    cli = cli_register(tmp_path, f"{src}.ply", f"{tgt}.ply", "--method", method)
    np.testing.assert_allclose(r.transform, np.array(cli["transform"]), rtol=0, atol=1e-9)
    assert r.method == cli["method"] and r.valid == cli["valid"]
    assert np.flatnonzero(r.inliers).tolist() == cli["inliers"]
    assert len(r.inliers) == cli["num_correspondences"] == len(r.src_points)
    if method == "auto":
        assert r.method_choice == cli["method_choice"]
    assert gmf.rotation_error_deg(r.transform, T_gt) < 15
    assert gmf.translation_error(r.transform, T_gt) < 0.30


@pytest.mark.skipif(not REAL.is_dir(), reason=f"no real data at {REAL}")
def test_register_equals_the_command_on_the_real_pair(tmp_path):
    src, tgt = REAL / "cloud_bin_6.ply", REAL / "cloud_bin_0.ply"
    T_gt = gmf.read_pose(REAL / "gt_T_0_6.txt")
    r = gmf.register(gmf.read_point_cloud(src), gmf.read_point_cloud(tgt))
    cli = cli_register(tmp_path, src, tgt)
    np.testing.assert_allclose(r.transform, np.array(cli["transform"]), rtol=0, atol=1e-9)
    assert gmf.rotation_error_deg(r.transform, T_gt) < 15
    assert gmf.translation_error(r.transform, T_gt) < 0.30
    labels = gmf.inlier_labels(r.src_points, r.tgt_points, T_gt, 0.10)
    scores = gmf.inlier_scores(r.inliers, labels)
    assert scores["precision"] > 0.5 and 0 < scores["true_inliers"] < len(labels)


@pytest.mark.skipif(not gmf.with_torch, reason="built without LibTorch")
def test_learned_method_with_images_equals_the_command(synth_pair, tmp_path):
    src, tgt, _ = synth_pair
    weights = next(m["path"] for m in gmf.models() if m["name"] == "pointdsc+gmf")
    r = gmf.register(gmf.read_point_cloud(f"{src}.ply"), gmf.read_point_cloud(f"{tgt}.ply"),
                     method="pointdsc", weights=str(weights),
                     src_image=gmf.read_image(f"{src}.color.png"),
                     tgt_image=f"{tgt}.color.png")
    cli = cli_register(tmp_path, f"{src}.ply", f"{tgt}.ply", "--method", "pointdsc", "--weights",
                       weights, "--src-image", f"{src}.color.png", "--tgt-image",
                       f"{tgt}.color.png")
    np.testing.assert_allclose(r.transform, np.array(cli["transform"]), rtol=0, atol=1e-6)
    assert r.selected == cli["selected"] and r.safeguard == cli["safeguard"]
    assert r.weights == str(weights)


KITTI = SHARED / "data/real/kitti_format_samples/velodyne_patchworkpp"


@pytest.mark.skipif(not KITTI.is_dir(), reason=f"no KITTI scans at {KITTI}")
def test_kitti_preset_equals_the_command(tmp_path):
    src, tgt = KITTI / "000005.bin", KITTI / "000000.bin"
    r = gmf.register(gmf.read_point_cloud(src), gmf.read_point_cloud(tgt), method="ransac",
                     preset="kitti")
    cli = cli_register(tmp_path, src, tgt, "--method", "ransac")  # .bin: the kitti preset
    assert cli["preset"] == "kitti"
    np.testing.assert_allclose(r.transform, np.array(cli["transform"]), rtol=0, atol=1e-9)
    assert 2.0 < r.transform[0, 3] < 6.0


def test_fpfh_and_match_feed_register(synth_pair):
    src, tgt, _ = synth_pair
    s, t = gmf.read_point_cloud(f"{src}.ply"), gmf.read_point_cloud(f"{tgt}.ply")
    sk, sf = gmf.fpfh(s)
    tk, tf = gmf.fpfh(t.points)
    assert sf.shape == (len(sk), 33) and sf.dtype == np.float32
    np.testing.assert_allclose(np.linalg.norm(sf, axis=1)[np.abs(sf).sum(1) > 0], 1, atol=1e-5)
    pairs = gmf.match(sk, sf, tk, tf)
    assert pairs.shape == (len(sk), 2)
    mutual = gmf.match(sk, sf, tk, tf, mutual=True)
    assert len(mutual) < len(pairs)
    # register matches mutually by default (the 3dmatch preset, as `gmf register`).
    corr = np.hstack([sk[mutual[:, 0]], tk[mutual[:, 1]]])
    given = gmf.register(None, None, method="ransac", correspondences=corr)
    # Given correspondences come without clouds, so free-space verification cannot run there.
    whole = gmf.register(s, t, method="ransac", free_space=False)
    np.testing.assert_array_equal(whole.src_indices, mutual[:, 0])
    np.testing.assert_allclose(given.transform, whole.transform, rtol=0, atol=1e-12)
    assert not given.free_space_changed
    with pytest.raises(ValueError, match="free_space=True"):
        gmf.register(None, None, method="ransac", correspondences=corr, free_space=True)
    every = gmf.register(s, t, method="ransac", mutual=False)
    np.testing.assert_array_equal(every.src_indices, pairs[:, 0])


def test_metrics():
    a = np.radians(30.0)
    T = np.eye(4)
    T[:3, :3] = [[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]]
    T[:3, 3] = [0.3, 0.4, 0.0]
    assert gmf.rotation_error_deg(T, np.eye(4)) == pytest.approx(30.0, abs=1e-9)
    assert gmf.translation_error(T, np.eye(4)) == pytest.approx(0.5, abs=1e-12)
    s = gmf.inlier_scores(np.array([1, 1, 0, 0], bool), np.array([1, 0, 1, 0]))
    assert (s["precision"], s["recall"], s["f1"]) == (0.5, 0.5, 0.5)


def test_errors_are_python_exceptions_with_the_message(tmp_path):
    with pytest.raises(ValueError, match=r"points: shape \(5, 2\); expected \(N, 3\)"):
        gmf.PointCloud(np.zeros((5, 2)))
    with pytest.raises(ValueError, match="dtype int64"):
        gmf.register(np.zeros((10, 3), np.int64), np.zeros((10, 3)))
    with pytest.raises(ValueError, match=r"src_image: shape \(4, 4\)"):
        gmf.register(np.zeros((10, 3)), np.zeros((10, 3)), src_image=np.zeros((4, 4), np.uint8),
                     tgt_image=np.zeros((4, 4, 3), np.uint8))
    with pytest.raises(gmf.IoError, match="missing.ply"):
        gmf.read_point_cloud(tmp_path / "missing.ply")
    (tmp_path / "bad.ply").write_text("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n")
    with pytest.raises(gmf.FormatError, match="bad.ply") as e:
        gmf.read_point_cloud(tmp_path / "bad.ply")
    assert isinstance(e.value, ValueError) and isinstance(e.value, gmf.Error)
    with pytest.raises(gmf.InvalidArgument, match="nosuch"):
        gmf.register(np.zeros((10, 3)), np.zeros((10, 3)), method="nosuch")
    with pytest.raises(ValueError, match="takes no weights"):
        gmf.register(np.zeros((10, 3)), np.zeros((10, 3)), method="ransac", weights="w.pt")


def write_depth_png(path, depth_mm):
    """A 16-bit single-channel PNG, as depth maps are stored."""
    import struct
    import zlib
    h, w = depth_mm.shape
    raw = b"".join(b"\0" + depth_mm[y].astype(">u2").tobytes() for y in range(h))

    def chunk(kind, data):
        return (struct.pack(">I", len(data)) + kind + data +
                struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))
    path.write_bytes(b"\x89PNG\r\n\x1a\n" +
                     chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 16, 0, 0, 0, 0)) +
                     chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


def test_a_depth_png_is_refused_as_a_view_as_the_command_does(synth_pair, tmp_path):
    src, tgt, _ = synth_pair
    depth = tmp_path / "d.png"
    write_depth_png(depth, np.full((3, 4), 1500, np.uint16))
    with pytest.raises(ValueError, match="16-bit single-channel PNG, i.e. a depth image"):
        gmf.register(gmf.read_point_cloud(f"{src}.ply"), gmf.read_point_cloud(f"{tgt}.ply"),
                     method="ransac", src_image=depth, tgt_image=depth)
    cli = subprocess.run([GMF, "register", f"{src}.ply", f"{tgt}.ply", "--src-image", str(depth),
                          "--tgt-image", str(depth)], capture_output=True, text=True)
    assert cli.returncode == 2 and "depth image" in cli.stderr


def test_images_given_to_a_method_that_ignores_them_warn(synth_pair):
    src, tgt, _ = synth_pair
    image = gmf.read_image(f"{src}.color.png")
    assert image.dtype == np.uint8 and image.shape == (240, 320, 3)
    with pytest.warns(UserWarning, match="does not read images"):
        gmf.register(gmf.read_point_cloud(f"{src}.ply"), gmf.read_point_cloud(f"{tgt}.ply"),
                     method="ransac", iterations=1000, src_image=image, tgt_image=image)


def test_long_calls_release_the_gil(synth_pair):
    src, tgt, _ = synth_pair
    s, t = gmf.read_point_cloud(f"{src}.ply"), gmf.read_point_cloud(f"{tgt}.ply")
    ticks = []
    stop = threading.Event()

    def tick():
        while not stop.is_set():
            ticks.append(time.monotonic())
            time.sleep(0.001)

    thread = threading.Thread(target=tick)
    thread.start()
    try:
        start = time.monotonic()
        gmf.register(s, t, method="sc2pcr")
        end = time.monotonic()
    finally:
        stop.set()
        thread.join()
    during = [x for x in ticks if start < x < end]
    # With the GIL held the ticker would not run at all during the call.
    assert end - start > 0.05 and len(during) >= 10, (end - start, len(during))


def test_shipped_models():
    models = {m["name"]: m for m in gmf.models()}
    assert models["pointdsc"]["gmf"] is False and models["pointdsc+gmf"]["gmf"] is True
    assert all(Path(m["path"]).is_file() for m in models.values())
