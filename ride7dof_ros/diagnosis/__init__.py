"""
Offline sim-to-real gap diagnosis: which unmodelled effect explains a recording's gap.

:mod:`~ride7dof_ros.diagnosis.metrics` defines residuals and errors,
:mod:`~ride7dof_ros.diagnosis.plant` simulates the nominal model plus candidate effects,
:mod:`~ride7dof_ros.diagnosis.candidates` holds the effect families and
:mod:`~ride7dof_ros.diagnosis.selection` fits, scores and selects them
(:class:`~ride7dof_ros.diagnosis.selection.GapDiagnosis`).
"""
