%YAML:1.0
---
image_width: 1088
image_height: 1920
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1681.244873046875, 0.0, 532.97369384375, 0.0, 1681.075439453125, 948.137390140625, 0.0, 0.0, 1.0 ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 4
   dt: d
   data: [ -0.000721609375, 0.002187234375, 9.5e-06, 1.078125e-05 ]
rvec: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ 1.6882754799999993, 1.0483220499999997, -0.41955852000000016 ]
tvec: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ 0.3211048899999996, 0.9563320600000009, 2.8907130499999996 ]
