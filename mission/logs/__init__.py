"""Flight logs: .tlog reading and writing, and the replay audit."""
