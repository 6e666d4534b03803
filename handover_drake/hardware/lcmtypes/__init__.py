"""LCM message definitions of the hardware boundary (``*.lcm``); Python bindings come from lcm-gen."""
