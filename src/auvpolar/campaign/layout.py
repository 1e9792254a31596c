"""The names of a campaign folder's files (store.py writes them, campaign_frame.py reads them; this
module imports nothing, so reading the names loads neither pyarrow nor pandas)."""
RECORD = "campaign.json"        # the configuration, versions, seed, spec hash
MANIFEST = "finished.jsonl"     # one line per finished chunk
CHUNKS = "chunks"               # chunks/NAME.parquet, one file per chunk
LOCK = "campaign.lock"          # the PID of the run holding the folder's exclusive lock (flock)
