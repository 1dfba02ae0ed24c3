%YAML:1.0
---
image_size: [ 320, 240 ]
K1: !!opencvmatrix
   rows: 3
   cols: 3
   dt: f
   data: [ 500.0, 0.0, 320.0, 0.0, 500.0, 200.0, 0.0, 0., 1.0 ]
D1: !!opencv-matix
   rows: 5
   cols: 1
   dt: f
   data: [ 0.01, -0.02, 0.0, 0.0, 0.0 ]
K2: !!opencv-matrix
   rows: 3
   cols: 3
   dt: f
   data: [ 500.0, 0.0, 320.0, 0.0, 500.0, 240.0, 0.0, 0.0, 1.0 ]
D2: !!opencv-matrix
   rows: 1
   cols: 5
   dt: f
   data: [ 0.0, 0.0, 0.0, 0.0, 0.0 ]
R: !!opeix
   rows: 3
   cols: 3
   dt: f
   data: [ 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0 ]
T: !!opencv-matrix
   rows: 3
   cols: 1
   dt: f
   data: [ -0.12, 0.0, 0.0 ]
