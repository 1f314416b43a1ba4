"""Studies and the paper reproduction: programs that answered a question once (see README.md)."""
