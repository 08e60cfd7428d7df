"""What a flight leaves behind: metrics, summaries, plots, rerun recordings, the files of a run, the viewers."""
