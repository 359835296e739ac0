"""Ground truth read from a bag's pose topic scores a trajectory as the same poses in a TUM file do (`vio eval
--gt BAG --gt-topic T`), for each pose message type; a wrong topic is a one-line error listing the topics."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mdvio.datasets.euroc.reader import open_euroc
from mdvio.datasets.rosbag.poses import read_bag_poses
from mdvio.datasets.rosbag.writer import BagLayout, write_bag
from mdvio.eval.trajectory_io import quat_wxyz, write_tum
from mdvio.vio.cli import main
from tests.helpers import shared_path


@pytest.fixture(scope="module")
def gt_bag(tmp_path_factory):
    seq = open_euroc(shared_path("euroc_v101_micro"))
    root = tmp_path_factory.mktemp("gt_bag")
    bag = write_bag(seq, root / "gt.bag", BagLayout(cams=(), imu=False))
    return seq, bag, root


def test_eval_on_a_bag_topic_matches_the_tum_file(gt_bag, rng, tmp_path, capsys):
    seq, bag, _ = gt_bag
    gt = seq.groundtruth
    est = gt.T_W_B[::2].copy()
    est[:, :3, 3] += rng.normal(0, 0.01, (len(est), 3))
    write_tum(tmp_path / "est.txt", gt.t_ns[::2] * 1e-9, est)
    shared = ["--est", str(tmp_path / "est.txt"), "--json"]
    assert main(["eval", "--gt", str(seq.root / "groundtruth.txt"), *shared]) == 0
    from_file = json.loads(capsys.readouterr().out)
    assert main(["eval", "--gt", str(bag), "--gt-topic", "/groundtruth", *shared]) == 0
    from_bag = json.loads(capsys.readouterr().out)
    assert from_bag["pairs"] == from_file["pairs"] == len(est)
    assert from_bag["ate"]["rmse"] == pytest.approx(from_file["ate"]["rmse"], rel=1e-9)
    assert main(["eval", "--gt", str(bag), *shared]) == 0  # the bag's only pose topic when none is named


def test_wrong_gt_topic_is_a_one_line_error(gt_bag, tmp_path, capsys):
    seq, bag, _ = gt_bag
    assert main(["eval", "--gt", str(bag), "--gt-topic", "/vicon", "--est", str(seq.root / "groundtruth.txt")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "/groundtruth (geometry_msgs/msg/PoseStamped)" in err


@pytest.mark.parametrize("msgtype", ["geometry_msgs/msg/TransformStamped", "nav_msgs/msg/Odometry"])
def test_other_pose_messages_give_the_same_poses(gt_bag, tmp_path, msgtype):
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    seq, _, _ = gt_bag
    store = get_typestore(Stores.ROS2_HUMBLE)
    T = store.types
    gt = seq.groundtruth
    with Writer(tmp_path / "poses", version=9) as writer:  # ROS 2, sqlite3 storage
        conn = writer.add_connection("/pose", msgtype, typestore=store)
        for t_ns, T_W_B in zip(gt.t_ns, gt.T_W_B, strict=True):
            header = T["std_msgs/msg/Header"](
                stamp=T["builtin_interfaces/msg/Time"](sec=int(t_ns) // 10**9, nanosec=int(t_ns) % 10**9), frame_id="w"
            )
            qw, qx, qy, qz = quat_wxyz(T_W_B[None, :3, :3])[0]
            q = T["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw)
            x, y, z = T_W_B[:3, 3]
            if msgtype.endswith("TransformStamped"):
                v = T["geometry_msgs/msg/Vector3"](x=x, y=y, z=z)
                msg = T[msgtype](header=header, child_frame_id="b", transform=T["geometry_msgs/msg/Transform"](v, q))
            else:
                pose = T["geometry_msgs/msg/Pose"](T["geometry_msgs/msg/Point"](x=x, y=y, z=z), q)
                cov = T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36))
                zero = T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
                twist = T["geometry_msgs/msg/TwistWithCovariance"](
                    twist=T["geometry_msgs/msg/Twist"](linear=zero, angular=zero), covariance=np.zeros(36)
                )
                msg = T[msgtype](header=header, child_frame_id="b", pose=cov, twist=twist)
            writer.write(conn, int(t_ns), store.serialize_cdr(msg, msgtype))
    t_ns, T_W_B = read_bag_poses(tmp_path / "poses", "/pose")
    np.testing.assert_array_equal(t_ns, gt.t_ns)
    np.testing.assert_allclose(T_W_B, gt.T_W_B, atol=1e-12)
