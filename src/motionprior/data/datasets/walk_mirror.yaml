# The cheapest custom data (compare's amp-mirror arm): the built-in DeepMimic walk (MIT) and
# its exact left/right mirror, equally weighted.
clips:
  - file: walk
    mirror: true
