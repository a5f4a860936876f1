"""Visible light positioning from ceiling-camera frames (thesis ch. 3; DESIGN.md 4.10).

A camera on the robot looks up at circular ceiling LEDs. Each LED broadcasts an
on-off-keyed (OOK) bit code; a rolling-shutter sensor exposes its rows one after
another, so the LED shows as horizontal stripes that identify it. The LED's
outline, fitted after removing the stripes and any occluder or image-border
edge, gives the camera's position relative to the LED; with the LED's world
position and the robot's tilt it gives the robot's position.

Modules: :mod:`~mapcal.vlp.camera` (camera model, rotations), :mod:`~mapcal.vlp.leds`
(LED database), :mod:`~mapcal.vlp.tilt` (IMU attitude), :mod:`~mapcal.vlp.frames`
(image folders and bags), :mod:`~mapcal.vlp.detect` (blobs and outlines),
:mod:`~mapcal.vlp.decode` (OOK ids), :mod:`~mapcal.vlp.fit` (ellipse and circle fits),
:mod:`~mapcal.vlp.pose` (camera and robot position), :mod:`~mapcal.vlp.pipeline`
(the whole job), :mod:`~mapcal.vlp.track` (ids across frames) and
:mod:`~mapcal.vlp.render` (ground-truth frames).

This package module stays light (no OpenCV): the command line reads the choices
below without loading the image code.
"""

#: How the camera-to-LED height is found (:mod:`~mapcal.vlp.pose`).
POSE_METHODS = ("plane", "range")
#: Outline models in rectified coordinates (:mod:`~mapcal.vlp.pose`).
OUTLINE_FITS = ("circle", "ellipse")
#: Ids carried across frames (:mod:`~mapcal.vlp.track`): largest time to a decoded fix, seconds,
#: and the fastest the robot is taken to move, m/s.
TRACK_MAX_DT_S = 0.5
TRACK_MAX_SPEED = 1.0
