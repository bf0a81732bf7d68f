"""The robot registry under the name users write: ``from finite_screw import
robots; robots.load("panda")``.

The code lives in :mod:`finite_screw.registry` (the table of robot names,
``robots/registry.json``), so that the module's name says what it is beside
:mod:`finite_screw.robot` (the Robot class); this module re-exports its
public names, nothing more.
"""

from __future__ import annotations

from .registry import (  # noqa: F401  (re-exports)
    CATEGORIES,
    CORPUS_PACKAGES,
    ERD,
    FORMATS,
    ROBOTS_DIR_ENV,
    RobotInfo,
    __all__,
    check_registry,
    corpus_package_dir,
    end_effector,
    entry,
    examples_robot_data_dir,
    info,
    load,
    model_path,
    names,
    test_urdf_names,
    test_urdf_path,
    urdf_path,
)
