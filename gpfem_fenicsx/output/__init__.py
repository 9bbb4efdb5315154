"""Writers (history, summary, fields), plots, progress and rank-0 logging."""
