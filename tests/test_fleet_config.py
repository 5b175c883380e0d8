"""Fleet files: validated like scenarios (unknown keys, one line per problem, exit 2), keys resolved."""

from __future__ import annotations

import pytest
import yaml

from swarmshape.cli import main
from swarmshape.errors import ScenarioError
from swarmshape.fleet.config import load_fleet, parse_fleet

KEY = "00112233445566778899aabbccddeeff"


def _fleet(**over):
    data = {"fleet": "lab", "central": {"id": 0, "key": KEY},
            "robots": [{"id": 1, "key": KEY[::-1]}, {"id": 2, "key": "ff" * 16}]}
    data.update(over)
    return data


def test_defaults_follow_chapter_7():
    f = parse_fleet(_fleet())
    assert f.cycle == 0.25 and f.timeouts.failure == 1.0 and f.timeouts.watchdog == 0.5
    assert f.network.mode == "peer" and f.network.listen == ["tcp/127.0.0.1:7447"]
    assert f.robots[1].body.axle == 0.12 and f.faults.loss == 0.0
    assert f.keys()[2] == bytes.fromhex("ff" * 16)


def _problems(data) -> list[str]:
    with pytest.raises(ScenarioError) as err:
        parse_fleet(data)
    return err.value.problems


@pytest.mark.parametrize("over, line", [
    ({"colour": 1}, "colour: unknown key"),
    ({"cycle": 0}, "cycle: must be > 0"),
    ({"fleet": "a/b"}, "fleet: letters, digits"),
    ({"central": {"id": 0, "key": "abcd"}}, "central: key must be at least 16 bytes"),
    ({"central": {"id": 0}}, "central: give exactly one of key and key_file"),
    ({"central": {"id": 1, "key": KEY}}, "ids must be distinct"),
    ({"network": {"mode": "router"}}, "network.mode: input should be 'peer' or 'client'"),
    ({"network": {"listen": ["http://x"]}}, "network.listen.0: string should match pattern"),
    ({"network": {"tls": {"password": "x"}}}, "network.tls.password"),
    ({"faults": {"loss": 1.0}}, "faults.loss: must be in [0, 1)"),
    ({"faults": {"latency": -0.1}}, "faults.latency: must be in [0, 10] seconds"),
    ({"robots": []}, "robots: needs at least 1 item"),
    ({"robots": [{"id": 70000, "key": KEY}]}, "robots.0.id: must be <= 65535"),
])
def test_every_problem_names_its_field(over, line):
    assert any(p.startswith(line) or line in p for p in _problems(_fleet(**over))), _problems(_fleet(**over))


def test_key_files_are_read_beside_the_fleet_file(tmp_path):
    (tmp_path / "keys").mkdir()
    (tmp_path / "keys" / "central.key").write_text("a-central-secret-of-enough-length\n")
    (tmp_path / "short.key").write_text("short")
    (tmp_path / "lab.yaml").write_text(
        f"fleet: lab\ncentral: {{id: 0, key_file: keys/central.key}}\nrobots:\n  - {{id: 1, key: {KEY}}}\n")
    fleet, keys = load_fleet(tmp_path / "lab.yaml")
    assert keys[0] == b"a-central-secret-of-enough-length" and len(keys) == 2
    (tmp_path / "bad.yaml").write_text(f"fleet: lab\ncentral: {{id: 0, key_file: short.key}}\n"
                                       f"robots:\n  - {{id: 1, key: {KEY}}}\n")
    with pytest.raises(ScenarioError, match="key_file: .* holds fewer than 16 bytes"):
        load_fleet(tmp_path / "bad.yaml")


def test_the_command_prints_one_line_per_problem_and_exits_2(tmp_path, capsys):
    good = tmp_path / "good.yaml"
    good.write_text(f"fleet: lab\ncentral: {{id: 0, key: {KEY}}}\nrobots:\n  - {{id: 1, key: {KEY}}}\n")
    bad = tmp_path / "bad.yaml"
    bad.write_text(f"fleet: lab\ncycle: -1\ncentral: {{id: 0, key: {KEY}}}\nrobots:\n"
                   f"  - {{id: 1, key: {KEY}, colour: red}}\n")
    assert main(["fleet", "validate", str(good)]) == 0
    assert "ok (fleet lab: 1 robots" in capsys.readouterr().out
    assert main(["fleet", "validate", str(bad), str(tmp_path / "missing.yaml")]) == 2
    err = capsys.readouterr().err.splitlines()
    assert f"{bad}: cycle: must be > 0, got -1" in err
    assert f"{bad}: robots.0.colour: unknown key" in err
    assert any(line.startswith(f"{tmp_path / 'missing.yaml'}: ") for line in err)


@pytest.mark.parametrize("argv, line", [
    (["fleet", "up", "ch7-case1-open"], "--simulated: fleet up starts simulated robots only"),
    (["fleet", "up", "ch7-case1-open", "--simulated", "--robots", "0"], "--robots: must be in 1..64"),
    (["fleet", "up", "ch7-case1-open", "--simulated", "--kill", "two@3"], "--kill: expected ROBOT@SECONDS"),
    (["fleet", "up", "ch7-case1-open", "--simulated", "--kill", "9@3"], "--kill: robot 9 is not in the fleet"),
    (["fleet", "up", "ch7-case1-open", "--simulated", "--loss", "1.5"], "faults.loss"),
    (["fleet", "up", "ch7-case1-open", "--simulated", "--time-scale", "0"], "--time-scale: must be in (0, 20]"),
    (["fleet", "up", "no-such-scenario", "--simulated"], "no-such-scenario"),
    (["fleet", "up", "ch7-case1-open", "--simulated", "--start-timeout", "-1"], "--start-timeout: must be in"),
])
def test_fleet_up_refuses_bad_options_in_one_line(argv, line, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and line in err[0]


def test_a_robot_not_in_the_fleet_file_is_refused(tmp_path, capsys):
    path = tmp_path / "fleet.yaml"
    path.write_text(yaml.safe_dump({"fleet": "lab", "central": {"id": 0, "key": KEY},
                                    "world": {"id": 5, "key": KEY}, "robots": [{"id": 1, "key": KEY}]}))
    assert main(["robot", "--id", "7", "--fleet", str(path), "--simulated"]) == 2
    assert "--id: robot 7 is not in" in capsys.readouterr().err
