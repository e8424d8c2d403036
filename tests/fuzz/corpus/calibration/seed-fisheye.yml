%YAML:1.0
---
image_width: 1280
image_height: 720
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 560., 0., 6.4120000000000005e+02, 0., 560.,
       3.5869999999999999e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 4
   dt: d
   data: [ 2.0000000000000000e-02, -4.0000000000000001e-03,
       8.0000000000000004e-04, -1.0000000000000000e-04 ]
distortion_model: fisheye
