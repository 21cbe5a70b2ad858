"""The OpenIGTLink server: PLUS's names, bad input refused, the port and signals handed back."""

from __future__ import annotations

import signal
import socket

import numpy as np
import pytest

from hardware.igtl import POSE_BACKLOG, IgtlServer, plus_name


def test_names_follow_plus():
    assert plus_name("bone_marker", "tracker") == "BoneMarkerToTracker"
    assert plus_name("hole_distal_1", "tracker") == "HoleDistal1ToTracker"


def test_bad_messages_are_refused_and_the_signals_come_back():
    before = signal.getsignal(signal.SIGINT)
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    with IgtlServer(port) as server:
        with pytest.raises(ValueError, match="finite"):
            server.send_transform("LaserToTracker", np.full((4, 4), np.nan))
        with pytest.raises(ValueError, match=r"\(H, W\)"):
            server.send_image("FluoroShot", np.zeros((2, 3, 4), np.uint16), np.eye(4))
        server.send_transform("BoneMarkerToTracker", np.eye(4))  # queued, no client: no wait
        assert server.sent == 1 and not server.connected
        for _ in range(POSE_BACKLOG + 9):  # nobody reads: past the backlog, poses are skipped
            server.send_transform("BoneMarkerToTracker", np.eye(4))
        assert (server.sent, server.skipped) == (POSE_BACKLOG, 10)
        server.send_string("GuidanceState", "imaging")  # a state is queued whatever the backlog
        assert server.sent == POSE_BACKLOG + 1
        with pytest.raises(OSError, match=f"127.0.0.1:{port}"):
            IgtlServer(port)  # taken
    assert signal.getsignal(signal.SIGINT) is before
