<?xml version="1.0"?>
<opencv_storage>
<image_width>1088</image_width>
<image_height>1920</image_height>
<camera_matrix type_id="opencv-matrix">
  <rows>3</rows>
  <cols>3</cols>
  <dt>d</dt>
  <data>
    1681.244873046875 0.0 532.97369384375 0.0 1681.075439453125 948.137390140625 0.0 0.0 1.0</data></camera_matrix>
<distortion_coefficients type_id="opencv-matrix">
  <rows>1</rows>
  <cols>4</cols>
  <dt>d</dt>
  <data>
    -0.000721609375 0.002187234375 9.5e-06 1.078125e-05</data></distortion_coefficients>
</opencv_storage>
