# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
The recorder process the node starts with ``record_path``, and the feed to it, without ROS.

:class:`RecorderProcess` starts :mod:`ride7dof_ros.ros.recorder` in a process of its own (and
its own process group, so that a Ctrl-C at the terminal reaches only the node), hands it the
node's serialised messages through a pipe (:class:`~ride7dof_ros.io.feed.FeedWriter`) and stops
it after the last sample.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

from ride7dof_ros.io.feed import FeedWriter


class RecorderProcess:
    """
    A running recorder and the writing end of its feed.

    Parameters
    ----------
    path : str or Path
        The new recording directory.
    namespace : str
        The node's namespace (the recorder subscribes its relative topics there).
    layout : str
        The vehicle layout, stored in the recording.
    also : sequence of str
        Topics recorded on top of the layout's (the ground truth the node publishes).
    diagnostics : bool
        Record ``/diagnostics`` too.
    batch : int
        Steps per write of the feed.
    max_pending : int
        Batches the feed keeps for a recorder held back (more are counted as lost).
    """

    def __init__(self, path: str | Path, namespace: str, layout: str, also=(),
                 diagnostics: bool = False, batch: int = 10, max_pending: int = 500) -> None:
        self.path = str(Path(path).absolute())
        cmd = [sys.executable, '-m', 'ride7dof_ros.ros.recorder', '--out', self.path,
               '--namespace', namespace, '--layout', layout]
        if diagnostics:
            cmd.append('--diagnostics')
        if also:  # recorded too, through the feed
            cmd += ['--also', *also]
        read_end, write_end = os.pipe()
        cmd += ['--feed', str(read_end)]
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

    def stop(self, timeout: float, flush: Callable[[], None],
             warn: Callable[[str], None]) -> dict[str, int]:
        """
        Hand the recorder every sample, then stop it; return the samples it could not get.

        ``flush`` waits until every DDS subscriber (the recorder among them) has acknowledged
        the node's messages; ``warn`` logs one line. The feed is written to its end (for
        ``timeout`` s at most) and closed before the signal; then SIGINT, SIGTERM and SIGKILL
        in turn, until the recorder has exited.
        """
        feed, self.feed = self.feed, None
        lost: dict[str, int] = {}
        if feed is not None:  # every sample, then the end of the pipe, before the signal
            feed.close(timeout)
            lost = dict(feed.lost)
        rec = self.process
        if rec.poll() is not None:
            return lost
        flush()  # the recorder has the last samples before it is told to stop
        for sig, wait in ((signal.SIGINT, 20.0), (signal.SIGTERM, 5.0), (signal.SIGKILL, 5.0)):
            rec.send_signal(sig)
            try:
                rec.wait(wait)
                return lost
            except subprocess.TimeoutExpired:
                warn(f'the recorder did not stop on {sig.name}')
        return lost
