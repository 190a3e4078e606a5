# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The recorder process the node starts with ``record_path``, and the feed to it, without ROS.

:class:`RecorderProcess` starts :mod:`ride7dof_ros.ros.recorder` in a process of its own (and
its own process group, so that a Ctrl-C at the terminal reaches only the node), hands it every
message to record through a pipe (:class:`~ride7dof_ros.io.feed.FeedWriter`), so that the
recorder needs no ROS and no DDS discovery, and ends the feed after the last sample, which
closes the recording.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

from ride7dof_ros.io.feed import FeedWriter

#: Longest wait for the recorder to close by itself after the end of its feed (s).
CLOSE_WAIT = 20.0


class RecorderProcess:
    """
    A running recorder and the writing end of its feed.

    Parameters
    ----------
    path : str or Path
        The new recording directory.
    layout : str
        The vehicle layout, stored in the recording.
    fed : dict
        The type of every topic (the node's resolved name) the node hands it through the feed:
        the recording holds exactly these.
    inputs : sequence of str
        The input topics among them (the commands the node took).
    tf_from : dict, optional
        Where the recorder takes ``/tf`` from (``--tf-from`` of
        :mod:`ride7dof_ros.ros.recorder`), when the node cannot publish it.
    batch : int
        Steps per write of the feed.
    max_pending : int
        Batches the feed keeps for a recorder held back (more are counted as lost).

    """

    def __init__(self, path: str | Path, layout: str, fed: dict[str, str], inputs=(),
                 tf_from: dict | None = None, batch: int = 10, max_pending: int = 500) -> None:
        self.path = str(Path(path).absolute())
        read_end, write_end = os.pipe()
        cmd = [sys.executable, '-m', 'ride7dof_ros.ros.recorder', '--out', self.path,
               '--layout', layout, '--feed', str(read_end),
               '--fed', *(f'{topic}={msgtype}' for topic, msgtype in fed.items())]
        if inputs:
            cmd += ['--fed-inputs', *inputs]
        if tf_from:
            cmd += ['--tf-from', json.dumps(tf_from)]
        try:
            self.process = subprocess.Popen(cmd, env=dict(os.environ), process_group=0,
                                            pass_fds=(read_end,))
        finally:
            os.close(read_end)
        #: The pipe of messages to the recorder (:mod:`ride7dof_ros.io.feed`).
        self.feed: FeedWriter | None = FeedWriter(write_end, batch=batch,
                                                  max_pending=max_pending)

    def poll(self) -> int | None:
        """Return the recorder's exit code, or None while it runs."""
        return self.process.poll()

    def state(self) -> str:
        """Return ``running`` or ``exited with code N`` (for ``/diagnostics``)."""
        code = self.process.poll()
        return 'running' if code is None else f'exited with code {code}'

    def stop(self, timeout: float, warn: Callable[[str], None]) -> dict[str, int]:
        """
        Hand the recorder every message, let it close; return the samples it could not get.

        The feed is written to its end (for ``timeout`` s at most) and closed: the recorder
        then writes what it read and closes the recording by itself. Only a recorder that has
        not exited :data:`CLOSE_WAIT` s later is sent SIGINT, SIGTERM and SIGKILL in turn;
        ``warn`` logs one line each.
        """
        feed, self.feed = self.feed, None
        lost: dict[str, int] = {}
        if feed is not None:  # every message, then the end of the pipe
            feed.close(timeout)
            lost = dict(feed.lost)
        rec = self.process
        for sig, wait in ((None, CLOSE_WAIT), (signal.SIGINT, 10.0), (signal.SIGTERM, 5.0),
                          (signal.SIGKILL, 5.0)):
            if sig is not None:
                warn(f'the recorder has not closed; sending {sig.name}')
                rec.send_signal(sig)
            try:
                rec.wait(wait)
                return lost
            except subprocess.TimeoutExpired:
                pass
        return lost
