# Cityscapes `labelIds` (cityscapesScripts labels.py) -> motion attribute, the paper's Table I.
# Any id not listed (0 unlabeled, 1 ego vehicle, 2 rectification border, 3 out of roi, > 33) is void.
unstable: {21: vegetation, 22: terrain, 23: sky}
moving:
  4: static  # Cityscapes' "static" class holds movable clutter (bins, signs on stands): Table I calls it moving
  5: dynamic
  19: traffic light
  24: person
  25: rider
  26: car
  27: truck
  28: bus
  29: caravan
  30: trailer
  31: train
  32: motorcycle
  33: bicycle
static:
  6: ground
  7: road
  8: sidewalk
  9: parking
  10: rail track
  11: building
  12: wall
  13: fence
  14: guard rail
  15: bridge
  16: tunnel
  17: pole
  18: polegroup
  20: traffic sign
