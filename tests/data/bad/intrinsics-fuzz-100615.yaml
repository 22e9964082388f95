%YAML 1.2
---
image_width: 1280
image_height: 960
camera_matrix: !!opencv-matrix
   rows: 3

   dt: d
   data: [ 1316., 0., 642.70000000000005, 0., 1317., 477.39999999999998,
       0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -0.32000000000000001, 0.62, 0.00020000000000000001,
       -0.00014999999999999999, 0. ]
intrinsics_sigma: !!opencv-matrix
   rows: 1
   cols: 9
   dt: d
   data: [ 0., 0.10000000000000001, 0.20000000000000001,
       0.30000000000000004, 0.40000000000000002, 0.5,
       0.60000000000000009, 0.70000000000000007, 0.80000000000000004 ]
intrinsics_sigma_names: fx fy cx cy k1 k2 p1 p2 k3
n_views: 12.
rms_reprojection_error_px: 0.25
