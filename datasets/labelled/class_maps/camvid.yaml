# CamVid, SegNet's 11-class release -> motion attribute, grouped as the paper's Table I groups Cityscapes.
# Any id not listed (11 unlabelled) is void.
unstable: {0: sky, 5: tree}
moving: {8: car, 9: pedestrian, 10: bicyclist}
static: {1: building, 2: pole, 3: road, 4: pavement, 6: sign-symbol, 7: fence}
