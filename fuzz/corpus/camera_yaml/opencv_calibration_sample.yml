%YAML:1.0
---
nframes: 13
image_width: 640
image_height: 480
board_width: 9
square_size: 2.5000000372529030e-02
aspectRatio: 1.
flags: 2
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 5.3591573396163199e+02, 0., 3.4228315473308373e+02, 0.,
       5.3591573396163199e+02, 2.3557082909788173e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ -2.6637260909660682e-01, -3.8588898922304653e-02,
       1.7831947042852964e-03, -2.8122100441115472e-04,
       2.3839153080878486e-01 ]
avg_reprojection_error: 3.9259098975581364e-01
per_view_reprojection_errors: !!opencv-matrix
   rows: 3
   cols: 1
   dt: f
   data: [ 1.92965463e-01, 1.18204820e+00,
       1.73180386e-01 ]
extrinsic_parameters: !!opencv-matrix
   rows: 2
   cols: 6
   dt: d
   data: [ 1.6866673097722978e-01, 2.7567195383689680e-01,
       1.3463666677617407e-02, -7.5217911266918208e-02,
       -1.0895943925991841e-01, 3.9970206949907272e-01,
       4.1331287656496363e-01, 6.4989015618432178e-01,
       -1.3371537960145106e+00, -5.8571677080547203e-02,
       8.2925805670236566e-02, 3.5381014833230601e-01 ]
