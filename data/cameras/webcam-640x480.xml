<?xml version="1.0"?>
<!-- ViSP camera calibration (vpXmlParserCamera). A 640x480 USB webcam with a ~60 degree horizontal field of
     view, like the paper's Microsoft LifeCam; replace it with your own calibration (README: calibration). -->
<root>
  <camera>
    <name>webcam</name>
    <image_width>640</image_width>
    <image_height>480</image_height>
    <model>
      <type>perspectiveProjWithoutDistortion</type>
      <px>554.3</px>
      <py>554.3</py>
      <u0>320</u0>
      <v0>240</v0>
    </model>
  </camera>
</root>
