"""MAVSDK 4.x native (`pip install mavsdk`) against `coreg serve`'s MAVLink
FTP and component metadata, written as a user writes them with the 4.x
asyncio API: list PX4's metadata directory and download the parameter
metadata with the Ftp plugin (burst and plain reads), compare it with the
vehicle's CRC32, and fetch the same metadata with the ComponentMetadata
plugin, which follows COMPONENT_METADATA's mftp:// URI as it does on PX4.

Each script runs in its own Python process (as `test_mavsdk_native.run`
does, for the same reason: libmavsdk aborts the process if a failing
test's traceback collects its Mavsdk first), with its own MAVSDK cache
directory so that a metadata file cached by an earlier run cannot stand in
for the download."""

import asyncio
import json
import os
import subprocess
import sys
import time
import zlib
from pathlib import Path

import pytest

pytest.importorskip("mavsdk.asyncio")
from mavsdk.asyncio.plugins.component_metadata import (  # noqa: E402
    ComponentMetadataAsync, MetadataType)
from mavsdk.asyncio.plugins.ftp import FtpAsync, FtpError, FtpResult  # noqa: E402
from mavsdk.plugins.ftp import FilesystemEntry  # noqa: E402
from test_mavsdk_native import connect  # noqa: E402

EXTRAS = "/etc/extras"


def mavlink_crc32(data: bytes) -> int:
    """MAVLink FTP's CRC32 (zero start, no final inversion), from zlib's,
    which inverts on the way in and out: independent of the vehicle's."""
    return ~zlib.crc32(data, 0xFFFFFFFF) & 0xFFFFFFFF


def check_parameter_metadata(doc: dict):
    """The parameter metadata names coreg's CPS_* parameters with their
    units, types and documentation, and PX4's ones too."""
    params = {p["name"]: p for p in doc["parameters"]}
    cps = [n for n in params if n.startswith("CPS_")]
    assert len(cps) >= 10, f"only {cps}"
    rate = params["CPS_RATE_REF"]
    assert (rate["type"], rate["units"]) == ("Float", "Hz"), rate
    assert "thesis" in rate["longDesc"], rate
    assert params["CPS_WIND_N"]["units"] == "m/s"
    assert params["CPS_MODE"]["type"] == "Int32"
    assert {v["value"] for v in params["CPS_WIND_TURB"]["values"]} == {0, 1, 2, 3}
    assert params["MPC_XY_CRUISE"]["units"] == "m/s"
    assert "RTL_RETURN_ALT" in params


async def ftp_list_and_download(port, outdir):
    mavsdk, drone, telemetry = await connect(port)
    ftp = FtpAsync(drone)
    listing = await ftp.list_directory(EXTRAS)
    files = {e.name: e.size_bytes for e in listing.entries
             if e.entry_type == FilesystemEntry.EntryType.FILE}
    print("-- Listed", EXTRAS, files)
    assert {"component_general.json", "parameters.json"} <= set(files), files
    root = await ftp.list_directory("/")
    assert any(e.name == "etc" and e.entry_type == FilesystemEntry.EntryType.DIRECTORY
               for e in root.entries), [str(e) for e in root.entries]

    downloaded = {}
    for burst in (True, False):
        local = Path(outdir) / ("burst" if burst else "plain")
        local.mkdir(parents=True)
        async for result, progress in ftp.download(f"{EXTRAS}/parameters.json", str(local), burst):
            pass
        downloaded[burst] = (local / "parameters.json").read_bytes()
        print(f"-- Downloaded parameters.json ({'burst' if burst else 'read'}):",
              len(downloaded[burst]), "bytes")
    assert downloaded[True] == downloaded[False]
    data = downloaded[True]
    assert len(data) == files["parameters.json"], "the listing's size is the file's"
    check_parameter_metadata(json.loads(data))

    # The vehicle's CRC32 of the file equals MAVSDK's of the download.
    same = await ftp.are_files_identical(str(Path(outdir) / "burst" / "parameters.json"),
                                         f"{EXTRAS}/parameters.json")
    assert same is True

    # The general file names the parameter file and its CRC.
    gen_dir = Path(outdir) / "general"
    gen_dir.mkdir()
    async for _ in ftp.download(f"{EXTRAS}/component_general.json", str(gen_dir), True):
        pass
    general = json.loads((gen_dir / "component_general.json").read_bytes())
    (entry,) = [t for t in general["metadataTypes"] if t["type"] == 1]
    assert entry["uri"] == "mftp://etc/extras/parameters.json", entry
    assert entry["fileCrc"] == mavlink_crc32(data)

    # Missing files and writes are refused, and at once (MAVSDK would
    # retry a request that got no answer for seconds).
    t0 = time.monotonic()
    with pytest.raises(FtpError) as missing:
        async for _ in ftp.download("/etc/extras/none.json", str(gen_dir), False):
            pass
    assert missing.value.result == FtpResult.FILE_DOES_NOT_EXIST
    with pytest.raises(FtpError) as write:
        await ftp.create_directory("/etc/extras/new")
    assert write.value.result == FtpResult.FILE_PROTECTED
    with pytest.raises(FtpError) as remove:
        await ftp.remove_file("/etc/extras/parameters.json")
    assert remove.value.result == FtpResult.FILE_PROTECTED
    assert time.monotonic() - t0 < 1.5


def test_ftp_list_and_download(serve, tmp_path):
    d = serve(66, speed=4.0)
    run_ftp(ftp_list_and_download, 90, tmp_path, d.api_port, str(tmp_path / "dl"))


async def component_metadata_parameters(port):
    mavsdk, drone, telemetry = await connect(port)
    metadata = ComponentMetadataAsync(drone)
    updates = metadata.subscribe_metadata_available()
    await metadata.request_autopilot_component()
    got = {}
    async for update in updates:
        print("-- Metadata available:", update.type, len(update.json_metadata))
        got[update.type] = update.json_metadata
        if update.type == MetadataType.ALL_COMPLETED:
            break
    assert MetadataType.PARAMETER in got, got.keys()
    check_parameter_metadata(json.loads(got[MetadataType.PARAMETER]))
    data = await metadata.get_metadata(1, MetadataType.PARAMETER)
    assert json.loads(data.json_metadata) == json.loads(got[MetadataType.PARAMETER])


def test_component_metadata_parameters(serve, tmp_path):
    d = serve(67, speed=4.0)
    run_ftp(component_metadata_parameters, 90, tmp_path, d.api_port)


def run_ftp(script, timeout, tmp_path, *args):
    """`test_mavsdk_native.run` for this file's scripts: the child process
    runs them through that module's `_child`, with MAVSDK's cache
    (XDG_CACHE_HOME) in `tmp_path`."""
    here = str(Path(__file__).resolve().parent)
    code = (f"import sys; sys.path.insert(0, {here!r}); import test_mavsdk_native as t; "
            f"import {Path(__file__).stem} as f; t.{script.__name__} = f.{script.__name__}; "
            f"t._child({script.__name__!r}, {args!r}, {timeout!r})")
    env = {**os.environ, "XDG_CACHE_HOME": str(tmp_path / "cache"), "HOME": str(tmp_path)}
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=timeout + 30, env=env)
    assert r.returncode == 0, f"{script.__name__} failed:\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}"
    print(r.stdout[-2000:])
