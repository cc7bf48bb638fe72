"""Plumbing shared by the command-line tools: options and progress bars."""
