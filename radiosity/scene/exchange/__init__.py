"""Scenes from other tools: Radiance (.rad), IFC, glTF materials and lights."""
