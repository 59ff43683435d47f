"""The command line's side of the equality tests: `coreg fly --json`."""

import json
import os
import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parents[3]


def coreg_bin() -> str:
    env = os.environ.get("COREG_BIN")
    if env:
        return env
    return str(Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target")) / "release" / "coreg")


def cli_fly(tmp_path: Path, mission: str, *flags: str) -> dict:
    """`coreg fly MISSION FLAGS --no-timing --json` run from the repository
    root; the JSON object it writes."""
    out = tmp_path / f"fly-{abs(hash((mission,) + flags))}.json"
    subprocess.run(
        [coreg_bin(), "fly", mission, *flags, "--no-timing", "--no-rrd", "--json", str(out)],
        cwd=REPO,
        check=True,
        capture_output=True,
    )
    return json.loads(out.read_text())


def flags(options: dict) -> list:
    """A sweep row's options as `coreg fly` flags."""
    out = []
    for k, v in sorted(options.items()):
        flag = "--" + k.replace("_", "-")
        if isinstance(v, bool):
            if v:
                out.append(flag)
        elif isinstance(v, list):
            for x in v:
                out += [flag, str(x)]
        else:
            out += [flag, str(v)]
    return out
