# A custom walking dataset: the DeepMimic walk plus DeepMimic's long walks in
# ../shared/data (paths relative to `root`, which is relative to this file).
root: ../../../shared/data/deepmimic/motions
clips:
  - file: walk
  - file: humanoid3d_long_walk3.txt
  - file: humanoid3d_walk_to_ready_mirror.txt
    weight: 0.5
