"""The `understudy` command line: one subcommand group per job."""
