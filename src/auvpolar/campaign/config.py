"""The campaign the command line asks for, validated before anything runs, and its identity.

    cfg = config.build(scenario_path, overrides, laws="paper,corrected", samples=1000,
                       vary=["e0=log:0.1:100", "theta0=uniform:-pi:pi"], mismatch=0.2, seed=1,
                       conditions="ideal,saturation", chunk=250)
    cfg.spec_hash        # sha256 of everything the rows depend on (not the workers, not the scheduler)

A bad value raises CampaignError naming the flag (`--vary`, `--samples`, ...) and the allowed form;
scenario values raise scenario.ScenarioError naming the key. Nothing here touches the disk.
"""
import hashlib
import json
import math
from dataclasses import asdict, dataclass

from .. import paths, registry, scenario
from .. import versions as package_versions

# The plant conditions of issue 11, (a)-(f): which truth-plant terms each switches on.
CONDITIONS = {
    "ideal": (),
    "saturation": ("saturation",),
    "current": ("current",),
    "mismatch": ("mismatch",),
    "noise": ("noise", "sampled"),          # (e): measurement noise with the controller at f_c
    "all": ("saturation", "current", "mismatch", "noise", "sampled"),
}
DISTRIBUTIONS = {"uniform": "uniform:LO:HI (LO < HI)", "log": "log:LO:HI (0 < LO < HI, log-uniform)"}
# --vary's two spellings: a campaign draws at random, a sweep steps evenly; each command refuses the other's
VARY_FORM = "KEY=DIST:LO:HI"
SWEEP_VARY = "KEY=START:STOP:COUNT"
MAX_SAMPLES = 10**9            # trajectories per law and condition
MAX_CHUNK = 10**6
SEED_MAX = 2**64 - 1
VERSIONED = ("auvpolar", "casadi", "dask", "distributed", "pyarrow", "numpy")


class CampaignError(ValueError):
    """A bad campaign argument: `flag` names it, the message gives the allowed form."""

    def __init__(self, flag, message):
        super().__init__(f"{flag}: {message}")
        self.flag = flag


@dataclass(frozen=True)
class Vary:
    key: str          # a scenario key of the start (e0, theta0, u0, ...)
    dist: str         # a key of DISTRIBUTIONS
    lo: float
    hi: float

    def text(self):
        return f"{self.key}={self.dist}:{self.lo!r}:{self.hi!r}"


@dataclass(frozen=True)
class Config:
    """Plain values only: it is pickled to every Dask worker and written to campaign.json."""
    scenario: dict            # the scenario's flat key -> value mapping (scenario.Scenario.values())
    source: str
    laws: tuple
    conditions: tuple
    samples: int
    vary: tuple               # of Vary
    mismatch: float           # delta per parameter drawn uniformly in [-|mismatch|, |mismatch|]
    seed: int
    chunk: int
    generated: str            # sha256 of the generated folder's spec.json: the laws and the C they run

    def scn(self):
        return scenario.validate(dict(self.scenario), source=self.source)

    def identity(self):
        """Everything the rows depend on. Not the chunking nor the workers (the rows are the same), nor the
        scenario file's name: its values are here, so the same scenario reached by another path, from
        another directory, is the same campaign."""
        d = asdict(self)
        d.pop("chunk")
        d.pop("source")
        d["vary"] = [asdict(v) for v in self.vary]
        return d

    @property
    def spec_hash(self):
        text = json.dumps(self.identity(), sort_keys=True, allow_nan=False)
        return hashlib.sha256(text.encode()).hexdigest()

    def record(self):
        """campaign.json: the full configuration, the versions, the seed and the spec hash."""
        return {"campaign": {**self.identity(), "chunk": self.chunk, "source": self.source}, "seed": self.seed,
                "spec_hash": self.spec_hash, "versions": versions()}

    @property
    def drawn(self):
        """The names of the drawn inputs, in the order they are drawn (draws.py)."""
        return tuple(v.key for v in self.vary) + delta_names()


def delta_names():
    return tuple(f"delta_{p}" for p in registry.load().param_names)


def versions():
    return package_versions.of(VERSIONED)


def parse_vary(text, scn):
    """'key=dist:lo:hi' -> Vary; key is one of the scenario's start keys."""
    allowed_keys = tuple(scn.initial)
    form = f"KEY=DIST:LO:HI with KEY one of {', '.join(allowed_keys)} and DIST " + " or ".join(DISTRIBUTIONS.values())
    if not isinstance(text, str) or "=" not in text:
        raise CampaignError("--vary", f"expected {form}, got {text!r}")
    key, spec = (t.strip() for t in text.split("=", 1))
    if key not in allowed_keys:
        raise CampaignError("--vary", f"{key!r} is not a start key of this scenario (the {scn.frame} start: "
                            f"{', '.join(allowed_keys)}), in {text!r}")
    parts = [p.strip() for p in spec.split(":")]
    if len(parts) == 3 and parts[0] not in DISTRIBUTIONS and _is_number(key, parts[0]):
        raise CampaignError("--vary", f"{text!r} is sweep's form ({SWEEP_VARY}: evenly spaced values, `auvpolar "
                            f"sweep`); a campaign draws each start at random: {VARY_FORM}, e.g. "
                            f"{key}=uniform:{parts[0]}:{parts[1]}")
    if len(parts) != 3 or parts[0] not in DISTRIBUTIONS:
        raise CampaignError("--vary", f"expected {form}, got {text!r}")
    dist = parts[0]
    try:
        lo, hi = (scenario.parse_number(key, p) for p in parts[1:])
    except scenario.ScenarioError:
        raise CampaignError("--vary", f"LO and HI must be numbers or multiples of pi, got {text!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise CampaignError("--vary", f"{DISTRIBUTIONS[dist]} needs finite LO < HI, got {text!r}")
    if dist == "log" and not lo > 0:
        raise CampaignError("--vary", f"{DISTRIBUTIONS[dist]} needs LO > 0, got {text!r}")
    rng = scenario.keys().keys[key].range
    for end in (lo, hi):                 # every drawn value must be a valid value of the key
        if end not in rng:
            raise CampaignError("--vary", f"{key} must be {scenario.allowed(key)}: {end!r} is not, in {text!r}")
    if key == "e0" and not lo > scn.e_stop:
        raise CampaignError("--vary", f"e0 must exceed e_stop = {scn.e_stop!r} m: LO = {lo!r} does not, in {text!r}")
    return Vary(key, dist, float(lo), float(hi))


def _is_number(key, text):
    try:
        scenario.parse_number(key, text)
    except scenario.ScenarioError:
        return False
    return True


def _integer(flag, value, lo, hi):
    try:
        n = int(str(value).strip())
    except ValueError:
        raise CampaignError(flag, f"must be an integer in [{lo}, {hi}], got {value!r}") from None
    if not lo <= n <= hi:
        raise CampaignError(flag, f"must be an integer in [{lo}, {hi}], got {n}")
    return n


WORKER_TIMEOUT = 60.0          # s: default wait for a --scheduler's first worker (--worker-timeout)
MAX_WAIT = 86400.0             # s: the longest --worker-timeout


def parse_seconds(flag, value, hi=MAX_WAIT):
    """A positive finite duration in seconds, at most `hi`."""
    try:
        t = float(str(value).strip())
    except ValueError:
        t = math.nan
    if not (math.isfinite(t) and 0 < t <= hi):
        raise CampaignError(flag, f"must be a number of seconds in (0, {hi:g}], got {value!r}")
    return t


def _seed(value, scn):
    """--seed, else the scenario's own seed key (the truth plant's [run] seed) when it has one, else 0."""
    if value is None:
        return int(scn.values().get("seed", 0))
    return _integer("--seed", value, 0, SEED_MAX)


def parse_mismatch(value):
    try:
        m = float(str(value).strip())
    except ValueError:
        m = math.nan
    if not (math.isfinite(m) and -1 < m < 1):
        raise CampaignError("--mismatch", f"must be a number M with |M| < 1 (each parameter's delta is drawn "
                            f"uniformly in [-|M|, |M|], truth = nominal (1 + delta) > 0), got {value!r}")
    return abs(m)


def parse_conditions(text):
    items = [c.strip() for c in str(text).split(",")]
    bad = [c for c in items if c not in CONDITIONS]
    if bad or not items:
        raise CampaignError("--conditions", f"must be a comma-separated list of {', '.join(CONDITIONS)}, got {text!r}")
    if len(set(items)) != len(items):
        raise CampaignError("--conditions", f"lists a condition twice: {text!r}")
    return tuple(items)


def spec_digest(folder=None):
    """sha256 of the generated folder's spec.json (default: this process's, paths.generated_dir())."""
    folder = paths.generated_dir() if folder is None else folder
    return hashlib.sha256((folder / "spec.json").read_bytes()).hexdigest()


def build(scenario_path, overrides, *, laws, samples, vary, mismatch, seed, conditions, chunk):
    """A validated Config (raises CampaignError or scenario.ScenarioError)."""
    scn = scenario.load(scenario_path, overrides=overrides, law=laws, backend="c")
    n = _integer("--samples", samples, 1, MAX_SAMPLES)
    varies = tuple(parse_vary(v, scn) for v in vary)
    keys = [v.key for v in varies]
    if len(set(keys)) != len(keys):
        raise CampaignError("--vary", f"varies a key twice: {', '.join(keys)}")
    return Config(scenario={k: _plain(v) for k, v in scn.values().items()}, source=scn.source, laws=tuple(scn.laws),
                  conditions=parse_conditions(conditions), samples=n, vary=varies,
                  mismatch=parse_mismatch(mismatch), seed=_seed(seed, scn),
                  chunk=_integer("--chunk", chunk, 1, MAX_CHUNK), generated=spec_digest())


def _plain(value):
    """A scenario value as strict JSON holds it: an infinite limit as the string the scenario reads back."""
    if isinstance(value, float) and not math.isfinite(value):
        return repr(value)            # 'inf', '-inf'
    return value


def from_record(rec):
    """The Config of a campaign.json (for --resume and the report); ValueError when it is not one."""
    try:
        c = dict(rec["campaign"])
        c["vary"] = tuple(Vary(**v) for v in c["vary"])
        c["laws"], c["conditions"] = tuple(c["laws"]), tuple(c["conditions"])
        return Config(**c)
    except (KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"its \"campaign\" object is not a campaign configuration "
                         f"({type(exc).__name__}: {exc})") from None
