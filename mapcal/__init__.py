"""mapcal: calibrate floor plans against SLAM occupancy maps with VLP landmarks.

The package is split by job: map I/O (:mod:`mapcal.gridmap`), key-point
ingest (:mod:`mapcal.keypoints`), transforms (:mod:`mapcal.transform`),
warping (:mod:`mapcal.warp`), the calibration pipeline
(:mod:`mapcal.calibrate`), scenario synthesis (:mod:`mapcal.synth`) and the
``mapcal`` command (:mod:`mapcal.cli`).
"""

__version__ = "0.1.0"
