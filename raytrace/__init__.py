"""The ray engine and the view-dependent pass: arrays in, arrays out (never imports radiosity)."""
