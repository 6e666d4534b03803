<?xml version="1.0"?>
<!-- Lets Drake's Parser resolve package://handover_drake_models/... to this directory without any
     network access (handover_drake.plant adds it with PackageMap.AddPackageXml). -->
<package format="2">
  <name>handover_drake_models</name>
  <version>0.1.0</version>
  <description>Primitive-geometry models for handover_drake: an iiwa-style arm with a paddle,
    the handed-over box and a table.</description>
  <maintainer email="handover-drake@example.com">handover_drake</maintainer>
  <license>BSD-3-Clause</license>
</package>
