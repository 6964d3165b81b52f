<?xml version="1.0"?>
<model name="corpus">
  <link name="base"/>
</model>
