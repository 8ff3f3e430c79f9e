<?xml version="1.0" encoding="UTF-8"?>
<!--
  A yarpmanager application for headcal: the robot's way to start modules. Copy it into a
  folder yarpmanager reads applications from (e.g. $ROBOT_CODE/.../app/headcal/scripts/, or
  ~/.local/share/yarp/applications/), and start headcal from yarpmanager's GUI or with
  `yarpmanager-console` (`load app headcal`, `run`).

  The module runs through `yarprun` on <node>: the `headcal` binary must be on that
  node's PATH (install -m 755 headcal /usr/local/bin/). headcal speaks YARP itself (no YARP
  libraries needed) and connects to the head's ports on its own, so the application has no
  <connection>: it only waits for the robot's head to be up (the <dependencies>).

  Edit: the node's name (a machine running yarprun), the robot's folder in
  robots-configuration (or give the config flag a robot.toml instead,
  examples/icub-eth.toml), and the robot's prefix in the port names (/icub).

  Written after icub-main's app/*/scripts/*.xml.template (module, node, parameters,
  stdio, tag, and dependencies' port timeouts as yarpmanager reads them).
-->
<application>
  <name>headcal</name>
  <description>Vestibular calibration of the iCub's neck: the headcal bridge, its console on http://NODE:8030/</description>

  <module>
    <name>headcal</name>
    <parameters>serve --robot yarp --icub-config /home/icub/robotology-superbuild/src/robots-configuration/iCubGenova11 --listen 0.0.0.0:8030 --data /home/icub/.local/share/headcal</parameters>
    <node>icubsrv</node>
    <!-- The banner (the console's URL with the control token) shows in yarpmanager's
         stdout window. -->
    <stdio>icubsrv</stdio>
    <dependencies>
      <port timeout="30.0">/icub/head/state:o</port>
      <port timeout="30.0">/icub/head/inertials/measures:o</port>
    </dependencies>
    <tag>headcal</tag>
    <description>headcal serve: the bridge between the browser console and the head</description>
  </module>
</application>
