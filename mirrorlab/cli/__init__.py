"""The command line: one module a command, each parsing its flags into one checked spec."""
