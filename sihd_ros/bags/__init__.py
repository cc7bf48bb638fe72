"""Bag input and output: batch CDR codecs, JointState reading, bag writing."""
