%YAML:1.0
---
image_width: 16
image_height: 12
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 520.9, 0., 13.1, 0., 521.0, 15.7, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0.2, -0.8, 0., 0., 1.1 ]
