"""Tools beside the pipeline: `vio classify` (MD-Net's classes per corner on images) and its belief overlays."""
