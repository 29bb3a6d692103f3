"""Shipped policies: one <robot>.pt file each, with its training log and curve."""
