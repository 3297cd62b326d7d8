"""The command line: every argparse of the `sgxcs` command lives here."""
