"""Package data: shipped policies and the like."""
