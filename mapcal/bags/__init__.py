"""Robot recordings (ROS 1 ``.bag``, ROS 2 sqlite3 ``.db3`` and ``.mcap``) read with ``rosbags``.

- :mod:`mapcal.bags.reader`: open a bag (storage detection, message
  definitions, one error family), list its topics and tf edges (``bag-info``);
- :mod:`mapcal.bags.tf`: a tf buffer over whole recordings, with vectorised
  interpolation and composition like tf2's ``lookupTransform``;
- :mod:`mapcal.bags.streams`: the VLP and SLAM streams of DESIGN 4.8 from a bag;
- :mod:`mapcal.bags.write`: write streams as bags (synthetic test data).
"""
