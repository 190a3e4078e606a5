# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Offline sim-to-real gap diagnosis: which unmodelled effect explains a recording's gap.

:func:`~ride7dof_ros.diagnosis.pipeline.diagnose` runs it all and returns one
:class:`~ride7dof_ros.diagnosis.pipeline.DiagnosisResult`;
:mod:`~ride7dof_ros.diagnosis.metrics` defines residuals and errors,
:mod:`~ride7dof_ros.diagnosis.plant` simulates the nominal model plus candidate effects,
:mod:`~ride7dof_ros.diagnosis.candidates` holds the effect families and their physical ranges,
:mod:`~ride7dof_ros.diagnosis.selection` fits, scores and selects them
(:class:`~ride7dof_ros.diagnosis.selection.GapDiagnosis`),
:mod:`~ride7dof_ros.diagnosis.localization` says where a residual lies and
:mod:`~ride7dof_ros.diagnosis.report` renders a result as ``report.json`` and ``report.html``.
"""
