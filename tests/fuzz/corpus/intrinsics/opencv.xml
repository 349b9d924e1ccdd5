<?xml version="1.0"?>
<opencv_storage>
<image_width>16</image_width>
<image_height>12</image_height>
<camera_matrix type_id="opencv-matrix">
  <rows>3</rows>
  <cols>3</cols>
  <dt>d</dt>
  <data>
    520.9 0. 13.1 0. 521.0 15.7 0. 0. 1.</data></camera_matrix>
<distortion_coefficients>
  <_>0.2</_><_>-0.8</_><_>0.</_><_>0.</_><_>1.1</_></distortion_coefficients>
</opencv_storage>
