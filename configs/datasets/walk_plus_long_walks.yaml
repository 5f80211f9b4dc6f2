# A custom walking dataset: the DeepMimic walk plus the long AMASS-derived walks in
# ../shared/data (paths relative to this file). Used by `motionprior compare --dataset`.
motions:
  - file: walk
    weight: 1.0
  - file: ../../../shared/data/deepmimic/motions/humanoid3d_long_walk3.txt
    weight: 1.0
  - file: ../../../shared/data/deepmimic/motions/humanoid3d_walk_to_ready_mirror.txt
    weight: 0.5
