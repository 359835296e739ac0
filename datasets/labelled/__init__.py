"""Labelled images for training and scoring MD-Net: CamVid, Cityscapes layout, and the class maps."""
