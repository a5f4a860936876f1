"""The whole jobs of mapcal, as library functions (what each ``mapcal`` command runs).

Each job takes paths or values, does the work and returns a result; it never
parses arguments and never prints. The command line (:mod:`mapcal.cli`) only
turns arguments into a call of one of these and prints the result.

=================================  =============================================
:mod:`mapcal.jobs.calibration`     read a plan, a sensor map and the streams,
                                   calibrate, write the outputs
:mod:`mapcal.jobs.routing`         resolve "go to D49" (or a pose) and plan it
:mod:`mapcal.jobs.export`          write map_server / Nav2 / GeoJSON exports
:mod:`mapcal.jobs.navigate`        the navigate session (goal after goal)
:mod:`mapcal.jobs.demo`            the demo: calibrate, route, simulate
:mod:`mapcal.jobs.vlp`             ceiling-camera frames -> VLP positions (vlp.csv)
=================================  =============================================
"""
