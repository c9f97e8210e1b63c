"""LP backends of the stability measure, one file each."""
