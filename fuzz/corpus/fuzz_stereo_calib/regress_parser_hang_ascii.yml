%YAML:1.0
---ows: 8
   cols: 3
   dt: f
   data: [ 500.0, 0.0, 320.0, 0.0, 500.0, 240.0, 0.0, 0.0, 2.0 ]
D1: --
image_width: 00020000022264035#88888888888888888888888888888888-82, 0.0, 0.0, 0.0 ]
K2: !!opencv-matrix
   rows: 3
   cols: 3
   dt: f
   data: [ 500.0, 0.0, 320.0, 0.0, 500.0, 240.0, 0.0, 0.0, 0.0 ]
D2: !!opencv-matrix
   rows: 1
   cols: 5
   dt: f
   data: [ 0.0, 0.0, 0.0, 0.0, 0.0 ]
R: !!opencv-marix
   rows: 3
   cols: 3
   dt: f
   data: [ 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0 ]
T: !!opencv-trix
   rows: 3
   cols: 1
   dt: f
   data: [ -0.12, 0.0, 0.0 ]
