%YAML:1.0
---
aruco_bc_dict: "m.dict_info"
aruco_bc_nmarkers: 1
aruco_bc_mInfoType: 1
aruco_bc_markers:
   - { id:-3, corners:[ [ -0.5, 0.5, 0. ], [ 0.5, 0.5, 0. ], [ 0.5, -0.5, 0. ], [ -0.5, -0.5, 0. ] ] }
