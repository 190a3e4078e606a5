# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Ride-comfort studies: thousands of offline runs over speed, road and the suspension setting.

:mod:`~ride7dof_ros.study.spec` reads a study YAML (``ride7dof sweep``) and expands it into
runs, :mod:`~ride7dof_ros.study.runs` simulates one run and computes its figures (ISO 2631-1
comfort, suspension travel, dynamic tire load), :mod:`~ride7dof_ros.study.engine` runs batches
of them (or of any task, such as the diagnoses of ``ride7dof fleet``) on Dask, with resume, and
:mod:`~ride7dof_ros.study.results` writes ``results.parquet``, ``results.csv`` and
``report.html``. Dask and pyarrow are the ``study`` extra, imported only where they are used.
"""
