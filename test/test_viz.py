"""The cable as shapes: marker and tf bytes, the bags' cable topics, the animation."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from dcv_control.apps import animate
from dcv_control.apps.runner import run_scenario
from dcv_control.core.config import load_scenario
from dcv_control.io import markers, topics, wire

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "params" / "dcv_paper.yaml"
#: The nominal scenario on a coarse grid (dt = 5 ms, N = 406): a 20 s run in seconds.
FAST = {"sim": {"dt": 0.005}, "disturbance": {"enabled": False}}


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("viz")
    fast = folder / "fast.yaml"
    fast.write_text(yaml.safe_dump({"/**": {"ros__parameters": FAST}}))
    out = folder / "run"
    run_scenario(load_scenario([PAPER, fast]), duration=20.0, out=out)
    return out


def test_marker_bytes_equal_rosbags_and_rclpy() -> None:
    """The packed CDR is what rosbags serialises from its own decoding, and rclpy's
    visualization_msgs reads it (the nodes publish these bytes)."""
    view = markers.CableView(20.0, 1000.0)
    x = np.linspace(0.0, 3.0, 11)
    samples = [
        (markers.MARKER_ARRAY_TYPE, markers.truth_cable(view, 1, np.sin(x), np.cos(x), 500.0,
                                                         0.3, -1.2, 2.0)),
        (markers.MARKER_ARRAY_TYPE, markers.truth_cable(view, 2, x, x, 500.0, 0.0, 0.0)),
        (markers.MARKER_ARRAY_TYPE, markers.estimate_cable(view, 3, x, -x, 500.0, -1.0,
                                                            sigma=np.ones(11))),
        (markers.TF_TYPE, markers.truth_tf(view, 4, 0.1, 0.2)),
    ]  # fmt: skip
    ts = wire.typestore()
    for msgtype, data in samples:
        assert bytes(ts.serialize_cdr(ts.deserialize_cdr(data, msgtype), msgtype)) == data
    from rclpy.serialization import deserialize_message, serialize_message
    from visualization_msgs.msg import MarkerArray

    from dcv_control.ros import interfaces  # noqa: F401  (the message libraries' paths)

    msg = deserialize_message(samples[0][1], MarkerArray)
    assert [m.id for m in msg.markers] == [0, 1, 2, 3, 5, 4]
    assert msg.markers[0].header.frame_id == markers.WORLD_FRAME
    assert msg.markers[4].text.startswith("lateral displacement x20")
    assert wire.canonical(markers.MARKER_ARRAY_TYPE, serialize_message(msg)) == samples[0][1]


def test_decoders_give_back_the_scene() -> None:
    view = markers.CableView(10.0, 1000.0)
    n = 301  # thinned: stride 2, 151 points
    z, w = np.zeros(n), np.full(n, 2.0 * 500.0 * 1e-3)  # u_x = 1e-3
    stamp, ms = markers.decode_marker_array(markers.truth_cable(view, 7, z, w, 500.0, 0.5, 1.5))
    assert stamp == 7
    line = ms[0]
    assert line.type == markers.LINE_STRIP
    assert len(line.points) == len(markers.line_nodes(n)) == 151
    # u = 0.5 + 1e-3 x exactly reaches b_L = 1.5 at x = L: no closure correction
    expect = 10.0 * (0.5 + 1e-3 * np.linspace(0.0, 1000.0, n)[markers.line_nodes(n)])
    np.testing.assert_allclose(line.points[:, 0], expect, rtol=1e-12)
    assert line.points[-1, 2] == -1000.0
    assert ms[1].position == (15.0, 0.0, -1000.0)  # the payload at s b_L
    assert ms[3].size[0] == 2 * 2.5 * 10.0  # the target zone, scaled as the cable
    assert {m.id: m.action for m in ms}[markers.ID_CURRENT] == markers.DELETE  # no current
    tf = markers.decode_transforms(markers.truth_tf(view, 7, 0.5, 1.5))
    assert tf == {"crane": (5.0, 0.0, 0.0), "payload": (15.0, 0.0, -1000.0)}
    # dcv-run's recorder derives the same frames from the cable message
    cable = markers.truth_cable(view, 7, z, w, 500.0, 0.5, 1.5)
    assert markers.tf_of_truth_cable(cable) == markers.truth_tf(view, 7, 0.5, 1.5)


def test_shape_anchors_and_errors() -> None:
    z, w = np.zeros(5), np.array([0.0, 1.0, 2.0, 1.0, 0.0])
    top = markers.cable_shape(z, w, 1.0, 4.0, top=1.0)
    assert top[0] == 1.0 and top[-1] == pytest.approx(1.0 + 2.0)  # trapezoid of w/2
    both = markers.cable_shape(z, w, 1.0, 4.0, top=1.0, bottom=0.0)
    assert (both[0], both[-1]) == (1.0, 0.0)
    bottom = markers.cable_shape(z, w, 1.0, 4.0, bottom=-1.0)
    assert bottom[-1] == -1.0 and np.allclose(np.diff(bottom), np.diff(top))
    with pytest.raises(markers.MarkerError, match="top"):
        markers.cable_shape(z, w, 1.0, 4.0)
    with pytest.raises(markers.MarkerError, match="lateral_scale"):
        markers.CableView(0.0, 1000.0)
    with pytest.raises(markers.MarkerError, match="sigma"):
        markers.cable_markers(markers.CableView(1.0, 1.0), "estimate", z, sigma=np.ones(3))
    assert markers.line_nodes(256).size == 256 and markers.line_nodes(2029).size <= 256


def test_bag_cables_decode_in_both_readers(bag: Path) -> None:
    """A dcv-sim bag holds both cable topics and /tf at viz.rate; mcap-ros2-support and
    rosbags decode them; one line point per (thinned) node."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.highlevel import AnyReader

    scenario = load_scenario([PAPER])
    n_nodes = round(scenario.physical.L / (scenario.constants.wave_speed * 0.005)) + 1
    wanted = {t.name for t in topics.VIZ_TOPICS}
    counts = dict.fromkeys(wanted, 0)
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["custom_data"]["viz.lateral_scale"] == "20.0"
    for name in meta["relative_file_paths"]:
        with open(bag / name, "rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            for _s, channel, _m, msg in reader.iter_decoded_messages(topics=sorted(wanted)):
                counts[channel.topic] += 1
                if channel.topic != topics.TF.name:
                    assert msg.markers[0].header.frame_id == "world"
                    assert len(msg.markers[0].points) == len(markers.line_nodes(n_nodes))
    assert counts == dict.fromkeys(wanted, 201)  # 10 Hz over 20 s, t = 0 included
    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic in wanted]
        assert {c.msgtype for c in conns} == {markers.MARKER_ARRAY_TYPE, markers.TF_TYPE}
        for conn, _t, data in reader.messages(connections=conns):
            msg = reader.deserialize(data, conn.msgtype)
            if conn.topic == topics.TF.name:
                assert [t.child_frame_id for t in msg.transforms] == ["crane", "payload"]


def _seen(img: np.ndarray, rc: tuple[int, int]) -> set[str]:
    """The colours of the frame's palette nearest to the pixels of the 5x5 block around
    ``rc`` (a video's chroma subsampling blends a thin line with its background)."""
    palette = {
        "truth": animate.TRUTH_COLOUR,
        "estimate": animate.ESTIMATE_COLOUR,
        "target": animate.TARGET_COLOUR,
        "white": (1.0, 1.0, 1.0),
        "black": (0.0, 0.0, 0.0),
    }
    names = list(palette)
    ref = 255.0 * np.array([palette[n] for n in names])
    r, c = rc
    block = img[r - 2 : r + 3, c - 2 : c + 3].reshape(-1, 1, 3).astype(float)
    return {names[i] for i in np.argmin(np.linalg.norm(block - ref, axis=2), axis=1)}


def test_animation_frames_and_content(bag: Path, tmp_path: Path) -> None:
    """Defaults on a 20 s bag: >= 200 frames read back; the first frame draws the truth
    (bowed by the initial data), the estimate (straight at 0 m) and the target zone where
    they belong, on a white background."""
    import imageio.v3 as iio

    out = tmp_path / "cable.mp4"
    seen: list[int] = []
    n = animate.animate(bag, out, progress=lambda done, total: seen.append(done))
    assert n == len(seen) == 201 and seen[-1] == 201
    frames = list(iio.imiter(out))
    assert len(frames) >= 200
    first = frames[0]
    assert first.shape == (animate.HEIGHT_PX, animate.WIDTH_PX, 3)
    f = animate.load_frames(bag)
    movie = animate.CableMovie(f)  # the same layout: pixels of data points
    k = len(f.depth) // 2
    truth_rc = movie.pixel(f.truth_u[0][k], f.depth[k])
    est_rc = movie.pixel(f.est_u[0][k], f.est_depth[k])
    assert abs(truth_rc[1] - est_rc[1]) >= 4  # apart by the initial bow
    assert "truth" in _seen(first, truth_rc)
    assert "estimate" in _seen(first, est_rc)
    assert _seen(first, movie.pixel(0.0, 1.035 * f.length)) == {"target"}
    empty = movie.pixel(0.6 * movie.ax_cable.get_xlim()[0], 0.5 * f.length)
    assert _seen(first, empty) == {"white"}


def test_animation_options_refused(bag: Path, tmp_path: Path) -> None:
    with pytest.raises(animate.AnimationError, match="mp4 or .gif"):
        animate.animate(bag, tmp_path / "x.avi")
    with pytest.raises(animate.AnimationError, match="--speed"):
        animate.animate(bag, tmp_path / "x.gif", speed=0.0)
    with pytest.raises(animate.AnimationError, match="--fps"):
        animate.animate(bag, tmp_path / "x.gif", fps=math.inf)
    assert animate.frame_times(2.0, 4.0, 10.0).size == 6  # 0, 0.4, ... 2.0 s


def test_foxglove_layout_names_only_recorded_topics(bag: Path) -> None:
    """foxglove/dcv.json is JSON, and every topic it names is in a dcv-sim bag, apart from
    the output of its own user script (``/studio_script/...``)."""
    text = (ROOT / "foxglove" / "dcv.json").read_text()
    layout = json.loads(text)
    assert layout["layout"]["first"] in layout["configById"]
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    recorded = {t["topic_metadata"]["name"] for t in meta["topics_with_message_count"]}
    named = set(re.findall(r"(?<![\w/.])(/[a-z_][a-z0-9_]*(?:/[a-z_][a-z0-9_]*)*)", text))
    scripts = {n for n in named if n.startswith("/studio_script/")}
    assert scripts == {"/studio_script/dcv/estimate_error"}
    assert named - scripts <= recorded, (named - scripts) - recorded
    assert {topics.TRUTH_CABLE.name, topics.ESTIMATE_CABLE.name, topics.TRUTH.name} <= named
