"""The heatmap model (U-Net), its A* dataset and training. The only place torch is imported.

Planning runs the shipped model with ONNX Runtime (:mod:`.infer`, :mod:`.ort_net`) and imports
torch only for a ``.pt`` weights file; ``dataset``, ``train`` and ``export-model`` use torch.
"""
