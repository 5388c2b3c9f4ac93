"""What a run leaves behind: the recording, metrics and lower bounds, report, plots."""
