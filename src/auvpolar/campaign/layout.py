"""The names of a campaign folder's files (store.py writes them, campaign_frame.py reads them; this
module imports nothing, so reading the names loads neither pyarrow nor pandas)."""
RECORD = "campaign.json"        # the configuration, versions, seed, spec hash
MANIFEST = "finished.jsonl"     # one line per finished chunk
CHUNKS = "chunks"               # chunks/NAME.parquet, one file per chunk
LOCK = "campaign.lock"          # the PID of the run holding the folder's exclusive lock (flock)
GROUP_SEP = "__"                # a chunk's name: LAW__CONDITION__LO-HI (condition names hold no GROUP_SEP)


def chunk_name(law, condition, lo, hi):
    """The name of the chunk of trajectories [lo, hi) of `law` under `condition`."""
    return f"{law}{GROUP_SEP}{condition}{GROUP_SEP}{lo:012d}-{hi:012d}"


def chunk_group(name):
    """(law, condition) of a chunk's name, read from the name alone (a law's name may hold GROUP_SEP)."""
    law, condition, _ = name.rsplit(GROUP_SEP, 2)
    return law, condition
