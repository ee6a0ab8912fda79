"""The `understudy` command line: one subcommand group per job.

The top shell: each module parses options, calls the core, the store, the services or the
benchmarks, and prints. It may import everything; nothing imports it but its own modules.
"""
