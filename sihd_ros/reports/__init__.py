"""What the tools write: warning codes and their schema, atomic output folders."""
