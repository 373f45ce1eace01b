"""Learned components of TOP: beta-VAE motion prior, lower-body balance policy, time optimization
policy; training, ONNX export, and their nodes."""
