# Copyright 2026 The ride7dof_ros authors
# SPDX-License-Identifier: Apache-2.0

"""
Emulators: independent test vehicles that write measured-like recordings with hidden effects.

They stand in for a real car or rig and must not share the equations of the model they test
(``test/test_architecture.py`` forbids importing :mod:`ride7dof_ros.core.model` here).
:mod:`~ride7dof_ros.emulator.testvehicle` is a nonlinear multibody model written from scratch
(:mod:`~ride7dof_ros.emulator.dynamics`), with the effects of
:mod:`~ride7dof_ros.emulator.effects`; :mod:`~ride7dof_ros.emulator.labels` writes what was
hidden.
"""

from ride7dof_ros.emulator.effects import (
                                           EFFECTS,
                                           LEDGE_DROP,
                                           PARAMETER_TARGETS,
                                           Effect,
                                           EffectForm,
                                           EffectParam,
                                           parse_effect,
                                           true_params,
)
from ride7dof_ros.emulator.labels import labels, visibility
from ride7dof_ros.emulator.testvehicle import DEFAULT_NOISE, INTERNAL_RATE_HZ, emulate

__all__ = ['DEFAULT_NOISE', 'EFFECTS', 'Effect', 'EffectForm', 'EffectParam', 'INTERNAL_RATE_HZ',
           'LEDGE_DROP', 'PARAMETER_TARGETS', 'emulate', 'labels', 'parse_effect', 'true_params',
           'visibility']
