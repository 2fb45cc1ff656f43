<?xml version="1.0"?>
<!-- Lets Drake resolve package://drake_pinch/... URLs to this folder. -->
<package format="2">
  <name>drake_pinch</name>
  <version>0.1.0</version>
  <description>Fingers and objects of Psomopoulou et al., Robotica 2018, for drake_pinch.</description>
  <maintainer email="drake_pinch@users.noreply.github.com">drake_pinch</maintainer>
  <license>BSD-3-Clause</license>
</package>
