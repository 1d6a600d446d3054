"""Only the right clients: safe defaults, user/password, TLS, mutual TLS, access control.

Each set-up runs a real ``zenstage serve`` on loopback with a ``--zenoh-config`` written at
test time (certificates from trustme): the right client drives the robot; a client without,
or with wrong, credentials gets one line saying what was refused (not a hang) and moves
nothing. ``client/examples/zenoh/`` holds the access-control example the last test runs.
"""

from __future__ import annotations

import json
import os
import socket
import time
from pathlib import Path

import pytest
from conftest import ROOT, WORLDS, run_cli
from serverfix import server_fixture  # noqa: F401  (the "server" fixture)
from zenstage.proxies import (
    PlayerClient,
    PlayerError,
    Position2dProxy,
    SimulationProxy,
    wire,
    zconfig,
)

pytestmark = pytest.mark.slow  # each starts servers (TLS, access control) and drives over them

S1 = WORLDS / "s1.world"
DUO = WORLDS / "duo.world"
EXAMPLE = ROOT / "client" / "examples" / "zenoh"
#: Seconds a refused client may take to say so (it retries until its timeout first).
REFUSE_TIMEOUT = 2.0


def _json(path: Path, data: dict) -> str:
    path.write_text(json.dumps(data))
    return str(path)


def _drive(endpoint: str, config: str | None, robot: str = "r0", steps: int = 10) -> float:
    """Connect, drive forward for ``steps`` steps; returns how far the robot went (m)."""
    c = PlayerClient(connect=endpoint, robot=robot, zenoh_config=config, timeout=10.0)
    try:
        pp = Position2dProxy(c)
        c.Read()
        x0, y0 = pp.GetXPos(), pp.GetYPos()
        for _ in range(steps):
            pp.SetSpeed(0.3, 0.0)
            c.Read()
        return float(((pp.GetXPos() - x0) ** 2 + (pp.GetYPos() - y0) ** 2) ** 0.5)
    finally:
        c.close()


def _refused(endpoint: str, config: str | None) -> str:
    with pytest.raises(PlayerError) as e:
        PlayerClient(connect=endpoint, zenoh_config=config, timeout=REFUSE_TIMEOUT)
    msg = e.value.GetErrorStr()
    assert "\n" not in msg
    return msg


def _udp_ports(pid: int) -> set[int]:
    """The UDP ports process ``pid`` has sockets on (from /proc)."""
    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            target = os.readlink(f"/proc/{pid}/fd/{fd}")
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    ports = set()
    for table in ("/proc/net/udp", "/proc/net/udp6"):
        with open(table) as f:
            for line in f.readlines()[1:]:
                cols = line.split()
                if cols[9] in inodes:
                    ports.add(int(cols[1].rsplit(":", 1)[1], 16))
    return ports


# -- safe defaults --------------------------------------------------------------------------
def test_an_empty_config_file_keeps_the_safe_defaults(server, tmp_path):
    empty = tmp_path / "empty.json5"
    empty.write_text("{}\n")
    d = zconfig.settings("router", file=str(empty), default_listen=[wire.endpoint()])
    assert d["scouting"]["multicast"]["enabled"] is False
    assert d["listen"]["endpoints"] == ["tcp/127.0.0.1:7447"]
    srv = server(S1, "--zenoh-config", str(empty))
    assert 7446 not in _udp_ports(srv.proc.popen.pid)  # no multicast scouting socket
    assert _drive(srv.endpoint, None) > 0.2
    # the file's own settings win where it gives them
    mc = _json(tmp_path / "mc.json5", {"scouting": {"multicast": {"enabled": True}}})
    assert zconfig.settings("router", file=mc)["scouting"]["multicast"]["enabled"] is True


def test_low_latency_transport_by_default_and_qos_when_a_file_asks(server, tmp_path):
    """The low-latency unicast transport (QoS off, which it needs) is the default; a file that
    turns QoS on gets Zenoh's default transport instead of a config Zenoh refuses, and a
    client with it still drives a server that has the low-latency one."""
    for mode in ("router", "client"):
        u = zconfig.settings(mode)["transport"]["unicast"]
        assert u["lowlatency"] is True and u["qos"]["enabled"] is False
    qos = _json(tmp_path / "qos.json5", {"transport": {"unicast": {"qos": {"enabled": True}}}})
    d = zconfig.settings("client", file=qos)
    assert d["transport"]["unicast"] == {"lowlatency": False, "qos": {"enabled": True}}
    zconfig.build(d, qos)  # Zenoh takes it
    srv = server(S1)
    assert _drive(srv.endpoint, qos) > 0.2


def test_listening_beyond_loopback_warns_unless_clients_must_authenticate(server, tmp_path):
    port = socket.socket()
    port.bind(("127.0.0.1", 0))
    free = port.getsockname()[1]
    port.close()
    srv = server(S1, "--listen", f"tcp/0.0.0.0:{free}")
    deadline = time.monotonic() + 30  # generous: it is printed at start-up
    while "with no authentication" not in srv.proc.output() and time.monotonic() < deadline:
        time.sleep(0.05)  # stderr has its own reader thread
    assert "warning: listening on tcp/0.0.0.0" in srv.proc.output()
    assert "with no authentication" in srv.proc.output()
    d = zconfig.settings("router", listen=[f"tcp/0.0.0.0:{free}"])
    assert zconfig.listens_openly(d) == [f"tcp/0.0.0.0:{free}"] and not zconfig.authenticates(d)
    auth = _json(
        tmp_path / "a.json5", {"transport": {"auth": {"usrpwd": {"dictionary_file": "u"}}}}
    )
    assert zconfig.authenticates(zconfig.settings("router", file=auth))
    assert zconfig.listens_openly(zconfig.settings("router", listen=["tcp/127.0.0.1:1"])) == []


def test_bad_config_files_are_one_line(tmp_path):
    bad = tmp_path / "bad.json5"
    bad.write_text("{ listen: ")
    for file, words in (
        (bad, "not JSON5"),
        (tmp_path / "none.json5", "no such Zenoh config file"),
    ):
        r = run_cli("serve", str(S1), "--zenoh-config", str(file), timeout=30)
        assert r.returncode == 2 and words in r.stderr and r.stderr.count("\n") == 1, r.stderr
        assert "Traceback" not in r.stderr and ".rs" not in r.stderr


# -- user and password ----------------------------------------------------------------------
def test_user_and_password(server, tmp_path):
    users = tmp_path / "users.txt"
    users.write_text("alice:wonderland\n")
    srv_cfg = _json(
        tmp_path / "srv.json5", {"transport": {"auth": {"usrpwd": {"dictionary_file": str(users)}}}}
    )
    srv = server(S1, "--zenoh-config", srv_cfg)
    good = _json(
        tmp_path / "good.json5",
        {"transport": {"auth": {"usrpwd": {"user": "alice", "password": "wonderland"}}}},
    )
    wrong = _json(
        tmp_path / "wrong.json5",
        {"transport": {"auth": {"usrpwd": {"user": "alice", "password": "nope"}}}},
    )
    assert _drive(srv.endpoint, good) > 0.2
    assert "refused the credentials of user 'alice'" in _refused(srv.endpoint, wrong)
    assert "it may want credentials" in _refused(srv.endpoint, None)
    # and nobody moved the robot meanwhile: the refused clients never got a session
    c = PlayerClient(connect=srv.endpoint, zenoh_config=good, timeout=10.0)
    try:
        assert SimulationProxy(c).GetPose2d("r0")[:2] == pytest.approx((1.5, 1.0), abs=1e-9)
    finally:
        c.close()


# -- TLS and mutual TLS -----------------------------------------------------------------------
@pytest.fixture(scope="module")
def certs(tmp_path_factory):
    trustme = pytest.importorskip("trustme")
    d = tmp_path_factory.mktemp("certs")
    ca = trustme.CA()
    srv = ca.issue_cert("127.0.0.1", "localhost")
    cli = ca.issue_cert("client.zenstage.test")
    other = trustme.CA()  # a CA the server does not trust
    stranger = other.issue_cert("stranger.zenstage.test")
    files = {
        "ca": ca.cert_pem,
        "server.key": srv.private_key_pem,
        "server.pem": srv.cert_chain_pems[0],
        "client.key": cli.private_key_pem,
        "client.pem": cli.cert_chain_pems[0],
        "stranger.key": stranger.private_key_pem,
        "stranger.pem": stranger.cert_chain_pems[0],
    }
    for name, blob in files.items():
        blob.write_to_path(str(d / name))
    return {k: str(d / k) for k in files}


def _tls(certs, mtls: bool, who: str | None = "client") -> dict:
    tls = {"root_ca_certificate": certs["ca"]}
    if mtls:
        tls["enable_mtls"] = True
    if who:
        tls.update(connect_private_key=certs[f"{who}.key"], connect_certificate=certs[f"{who}.pem"])
    return {"transport": {"link": {"tls": tls}}}


def _tls_server(certs, mtls: bool) -> dict:
    tls = {
        "root_ca_certificate": certs["ca"],
        "listen_private_key": certs["server.key"],
        "listen_certificate": certs["server.pem"],
    }
    if mtls:
        tls["enable_mtls"] = True
    return {"transport": {"link": {"tls": tls}}}


def test_tls(server, tmp_path, certs):
    srv = server(
        S1, "--zenoh-config", _json(tmp_path / "s.json5", _tls_server(certs, False)), protocol="tls"
    )
    assert srv.endpoint.startswith("tls/")
    ok = _json(tmp_path / "c.json5", _tls(certs, False, None))
    assert _drive(srv.endpoint, ok) > 0.2
    assert "TLS handshake failed" in _refused(srv.endpoint, None)  # no CA: not trusted


def test_mutual_tls(server, tmp_path, certs):
    srv = server(
        S1, "--zenoh-config", _json(tmp_path / "s.json5", _tls_server(certs, True)), protocol="tls"
    )
    ok = _json(tmp_path / "c.json5", _tls(certs, True, "client"))
    assert _drive(srv.endpoint, ok) > 0.2
    no_cert = _json(tmp_path / "n.json5", _tls(certs, True, None))
    assert "we offer none: mutual TLS?" in _refused(srv.endpoint, no_cert)
    stranger = _json(tmp_path / "x.json5", _tls(certs, True, "stranger"))
    assert "TLS handshake failed" in _refused(srv.endpoint, stranger)


# -- access control: each client only its own robot -------------------------------------------
def test_access_control_example_keeps_each_client_to_its_robot(server, tmp_path):
    srv = server(DUO, "--zenoh-config", _acl_example(tmp_path))
    alice, bob = str(EXAMPLE / "alice.json5"), str(EXAMPLE / "bob.json5")
    assert _drive(srv.endpoint, alice, "r0") > 0.2  # alice drives r0
    a = PlayerClient(connect=srv.endpoint, robot="r0", zenoh_config=alice, timeout=10.0)
    try:
        Position2dProxy(a)
        a.Read()
        cmd = wire.pack({"vel": [0.5, 0.0, 0.0]})
        key = wire.device_key(a.prefix, "r1", "position2d", 0, "cmd")
        a.transport.command(key, cmd)  # straight on r1's key: the router denies it
        a._pending[key] = cmd  # inside alice's ready mark for r0: the server refuses it
        for _ in range(10):
            a.Read()
        sim = SimulationProxy(a)
        assert sim.GetPose2d("r1")[:2] == pytest.approx((1.0, 4.5), abs=1e-9)  # r1 never moved
        stats = wire.unpack(
            a.transport.request(wire.sim_request_key(a.prefix, "stats"), wire.pack({}), 5.0)
        )
    finally:
        a.close()
    assert any("is not its robot's" in k or "r1/position2d/0/cmd" in k for k in stats["dropped"])
    assert _drive(srv.endpoint, bob, "r1") > 0.2  # bob drives r1


def test_a_client_the_access_control_refuses_says_so_at_once(server, tmp_path):
    """alice on bob's robot: Zenoh's access control drops her puts without a word, so the
    server waited for her ready marks and she said "no data" after 30 s (Read's timeout); now
    one line saying she was refused, about 1 s after her first waiting Read."""
    srv = server(DUO, "--zenoh-config", _acl_example(tmp_path))
    alice = str(EXAMPLE / "alice.json5")
    c = PlayerClient(connect=srv.endpoint, robot="r1", zenoh_config=alice, timeout=10.0)
    try:
        pp = Position2dProxy(c)
        c.Read()  # the state found on connecting: no ready mark yet
        pp.SetSpeed(0.3, 0.0)
        t0 = time.monotonic()
        with pytest.raises(PlayerError) as e:
            c.Read()  # sends the ready mark the router drops, waits for a step
        took = time.monotonic() - t0
    finally:
        c.close()
    print(f"refused {took:.2f} s after the Read began")
    msg = e.value.GetErrorStr()
    assert "\n" not in msg and msg.startswith("refused by the server's access control")
    assert "duo/r1/ready" in msg and "user 'alice'" in msg
    assert took < 10.0  # was 30 s; measured 0.94-0.97 s (0.5 s, a second ask 0.3 s later)
    # the command line says it in one line (its wall time is mostly Python starting up)
    wander = str(ROOT / "client/examples/wander.py")
    r = run_cli("run", wander, "--robot", "r1", "--connect", srv.endpoint, "--zenoh-config", alice)
    assert r.returncode != 0 and r.stderr.count("\n") == 1, r.stderr
    assert "refused by the server's access control" in r.stderr
    assert _drive(srv.endpoint, alice, "r0") > 0.2  # and her own robot she still drives


def _acl_example(tmp_path: Path) -> str:
    """The access-control example as shipped, its paths made absolute for the test."""
    text = (EXAMPLE / "acl-server.json5").read_text()
    text = text.replace('"client/examples/zenoh/users.txt"', json.dumps(str(EXAMPLE / "users.txt")))
    text = text.replace('listen: { endpoints: ["tcp/127.0.0.1:7447"] },', "")
    return _json_text(tmp_path / "acl.json5", text)


def _json_text(path: Path, text: str) -> str:
    path.write_text(text)
    return str(path)
