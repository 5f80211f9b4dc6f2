# The custom-dataset arm of the comparison: CMU walking captures plus the built-in DeepMimic
# walk. The captures are read from ../shared/data/cmu (CMU Graphics Lab Motion Capture
# Database: free for research and commercial use, see that folder's README) and retargeted
# onto humanoid28 when the dataset is built; they are never copied into this repository.
#   motionprior data build configs/datasets/cmu_walks.yaml -o runs/cmu_walks.npz
#   motionprior train --motion runs/cmu_walks.npz ...
root: ../../../shared/data/cmu
clips:
  - file: walk            # built-in (DeepMimic, MIT)
  - glob: "07_01.bvh"     # subject 07 walk (a source of IsaacGymEnvs' walk)
    mirror: true
    ground: frame         # walks have no flight phase: a foot on the floor in every frame
  - glob: "35_01.bvh"     # subject 35 walk
    mirror: true
    ground: frame
  - glob: "131_01.bvh"    # stylised walk: start, walk, stop; the walking stretch only
    trim: [3.75, 6.0]
    mirror: true
    ground: frame
