"""The heatmap model (U-Net), its A* dataset and training. The only place torch is imported."""
