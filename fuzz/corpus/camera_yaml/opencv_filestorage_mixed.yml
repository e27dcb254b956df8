%YAML:1.0
---
calibration_time: "Wed 08 Dec 2021 05:13:09 PM MSK"
images:
  - left01.jpg
  - 'left 02.jpg'
board: { width: 9 }
image_width: 320
image_height: 240
cameraMatrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 300., 0., 160., 0., 310., 120., 0., 0., 1. ]
distCoeffs: !!opencv-matrix
   rows: 8
   cols: 1
   dt: d
   data: [ 0.1, -0.2, 0.001, 0.002, 0.03, 0., 0., 0. ]
