"""Where the generated artifacts live: AUVPOLAR_GENERATED, else generated/ beside src/."""
import os
from pathlib import Path


def generated_dir():
    env = os.environ.get("AUVPOLAR_GENERATED")
    path = Path(env) if env else Path(__file__).resolve().parents[2] / "generated"
    if not (path / "proofs.json").is_file():
        raise FileNotFoundError(f"no generated artifacts at {path}: run `make derive` (or set AUVPOLAR_GENERATED)")
    return path
