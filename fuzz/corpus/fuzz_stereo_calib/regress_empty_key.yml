%YAML:1.0
---
image_width: 640
image_height: 480
K1: !!opencv-matrix
   rows: 3
   : 1
   cols: 5
   dt: d
   data:ncv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ Í.0, 0.0, 0.0, 0.0, 0.0 ]
R: !!opencv-matrix
   row-0.12, 0.0, 0.0 ]
