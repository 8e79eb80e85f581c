"""Local frame, exact free-space geometry and the U-Net raster."""
