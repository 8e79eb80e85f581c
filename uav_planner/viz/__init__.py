"""Visualisation: rerun recordings and PNG figures."""
