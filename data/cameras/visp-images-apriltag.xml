<?xml version="1.0"?>
<!-- The camera of visp-images-data's AprilTag/AprilTag.pgm (a 640x480 photo of ten 36h11 tags, 0.053 m), as
     given with the data set; no distortion. Used by the tracking tests and `clearview track` examples. -->
<root>
  <camera>
    <name>apriltag-sample</name>
    <image_width>640</image_width>
    <image_height>480</image_height>
    <model>
      <type>perspectiveProjWithoutDistortion</type>
      <px>615.1674805</px>
      <py>615.1675415</py>
      <u0>312.1889954</u0>
      <v0>243.4373779</v0>
    </model>
  </camera>
</root>
