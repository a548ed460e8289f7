"""Broken policy and theta files fail at load time with a message that names the file, what was
expected and how to get a good one; ``airhockey ship`` checks an artifact before writing it."""

import json
import shutil

import numpy as np
import pytest

import airhockey.diagrams.skills as skills
from airhockey.diagrams.skills import MakeSkill, SkillConfigs, load_tuning
from airhockey.systems.policy_network import ArtifactError, PolicyNetwork
from airhockey.systems.skill import Skill

SHIPPED_DEFEND = skills.default_policy_path("iiwa", Skill.DEFEND)
REMEDY = r"git checkout -- .*airhockey ship RUN_DIR"


def _good_policy(obs=23, act=7, hidden=(8,)):
    rng = np.random.default_rng(0)
    sizes = [obs, *hidden, act]
    return PolicyNetwork(
        [rng.normal(size=(b, a)) for a, b in zip(sizes, sizes[1:])], [rng.normal(size=b) for b in sizes[1:]]
    )


def _broken_files(tmp_path):
    """(name, path, what the message must say) for each kind of broken policy file."""
    import torch

    garbage = tmp_path / "garbage.pt"
    garbage.write_bytes(b"this is not a checkpoint" * 10)
    truncated = tmp_path / "truncated.pt"
    truncated.write_bytes(SHIPPED_DEFEND.read_bytes()[:2000])
    empty = tmp_path / "empty.pt"
    empty.write_bytes(b"")
    other = tmp_path / "other.pt"
    torch.save({"format": "something-else"}, other)
    bad_bias = tmp_path / "bad_bias.pt"
    _good_policy().save(bad_bias)
    data = torch.load(bad_bias, weights_only=True)
    data["state_dict"]["layers.1.bias"] = torch.zeros(3)
    torch.save(data, bad_bias)
    no_layer = tmp_path / "no_layer.pt"
    del data["state_dict"]["layers.0.weight"]
    torch.save(data, no_layer)
    nan = tmp_path / "nan.pt"
    policy = _good_policy()
    policy.weights[0][0, 0] = np.nan
    policy.save(nan)
    return [
        ("garbage", garbage, "cannot be read as a torch checkpoint"),
        ("truncated", truncated, "cannot be read as a torch checkpoint"),
        ("empty", empty, "cannot be read as a torch checkpoint"),
        ("format", other, "is not an airhockey-policy-v1 policy file"),
        ("shape", bad_bias, r"layers.1.bias has shape \(3,\), its sizes \[23, 8, 7\] need \(7,\)"),
        ("key", no_layer, "its state_dict has no tensor 'layers.0.weight'"),
        ("nan", nan, "layers.0.weight has non-finite values"),
        ("missing", tmp_path / "missing.pt", "no such policy file"),
    ]


def test_every_kind_of_broken_policy_file_is_named_with_the_problem_and_the_remedy(tmp_path):
    for name, path, problem in _broken_files(tmp_path):
        with pytest.raises(ArtifactError, match=rf"{path}: {problem}.*expected a torch.save file.*{REMEDY}"):
            PolicyNetwork.load(path)
        with pytest.raises(ArtifactError, match=str(path)):  # through the skills, at build time
            MakeSkill(Skill.DEFEND, "iiwa", 0.02, SkillConfigs(policies={"defend": str(path)}))
    with pytest.raises(FileNotFoundError):  # still what a missing file raised before
        PolicyNetwork.load(tmp_path / "missing.pt")


def test_a_policy_of_the_wrong_size_is_named_by_the_skill_that_cannot_host_it(tmp_path):
    path = tmp_path / "small.pt"
    _good_policy(obs=10, act=3).save(path)
    assert PolicyNetwork.load(path).path == path
    with pytest.raises(
        ArtifactError,
        match=rf"{path}: the policy maps 10 -> 3 values, but the defend skill has a "
        rf"state of 23 and 7 joints; expected a iiwa policy of 23 -> 7",
    ):
        MakeSkill(Skill.DEFEND, "iiwa", 0.02, SkillConfigs(policies={"defend": str(path)}))
    with pytest.raises(ArtifactError, match="its obs_dim is 10, this use needs 23"):
        PolicyNetwork.load(path, obs_dim=23)


@pytest.fixture
def models_copy(tmp_path, monkeypatch):
    """A copy of the shipped models/policies and models/theta that the skills load by default."""
    policies, theta = tmp_path / "policies", tmp_path / "theta"
    shutil.copytree(skills.POLICY_DIR, policies)
    shutil.copytree(skills.THETA_DIR, theta)
    monkeypatch.setattr(skills, "POLICY_DIR", policies)
    monkeypatch.setattr(skills, "THETA_DIR", theta)
    return tmp_path


def test_a_garbage_shipped_policy_stops_the_hierarchical_agent_with_the_file_named(models_copy):
    from airhockey.diagrams.hierarchical_agent import HierarchicalAgent

    defend = models_copy / "policies" / "iiwa" / "defend.pt"
    defend.write_bytes(b"\x80\x04garbage")
    with pytest.raises(ArtifactError, match=rf"{defend}: cannot be read as a torch checkpoint.*{REMEDY}") as info:
        HierarchicalAgent("iiwa")
    assert "weights_only" not in str(info.value)  # torch's advice for this case would not help


def test_a_deleted_shipped_artifact_fails_while_a_robot_without_one_falls_back(models_copy):
    (models_copy / "policies" / "iiwa" / "home.pt").unlink()
    with pytest.raises(ArtifactError, match="home.pt: no such policy file, though .*shipped.json lists it"):
        MakeSkill(Skill.HOME, "iiwa", 0.02)
    (models_copy / "theta" / "iiwa" / "hit.json").unlink()
    with pytest.raises(ArtifactError, match="hit.json: no such hit theta file, though .*shipped.json lists it"):
        MakeSkill(Skill.HIT, "iiwa", 0.02)
    assert MakeSkill(Skill.DEFEND, "planar", 0.02).policy is None  # nothing shipped for the planar arm


def test_an_install_without_the_training_records_still_fails_on_a_missing_shipped_policy(models_copy):
    """A wheel carries the artifacts and shipped.json but not the <skill>_training/ records: a
    missing policy there stops the agent instead of giving the rule-based skill in its place."""
    from airhockey.diagrams.hierarchical_agent import HierarchicalAgent

    for record in [*models_copy.glob("*/*/*_training")]:
        shutil.rmtree(record)
    (models_copy / "policies" / "iiwa" / "defend.pt").unlink()
    with pytest.raises(FileNotFoundError, match="defend.pt: no such policy file, though .*shipped.json lists it"):
        HierarchicalAgent("iiwa")
    assert MakeSkill(Skill.DEFEND, "iiwa", 0.02, SkillConfigs(policies={"defend": None})).policy is None  # asked for


def test_shipped_json_lists_exactly_the_shipped_artifacts():
    for folder, pattern in ((skills.POLICY_DIR, "*/*.pt"), (skills.THETA_DIR, "*/*.json")):
        listed = json.loads((folder / skills.SHIPPED_LIST).read_text())
        assert sorted(f"{kind}/{name}" for kind, names in listed.items() for name in names) == sorted(
            str(p.relative_to(folder)) for p in folder.glob(pattern)
        )


@pytest.mark.parametrize(
    "text, problem",
    [
        ('{"theta": [0.01, 0.03', "is not valid JSON"),
        ("", "is not valid JSON"),
        ("[1, 2, 3, 4]", "holds a JSON list, not an object"),
        ('{"theta": [1, 2]}', r"'theta' is \[1, 2\]"),
        ('{"theta": [0.01, NaN, 0.0003, 0.0001]}', "'theta' is"),
        ('{"theta": [0.01, "a", 0.0003, 0.0001]}', "'theta' is"),
        ('{"theta": [0.01, 0.03, 0.0003, 0.0001], "parameters": {"no_such_field": 1.0}}', "'parameters' is"),
        ('{"theta": [0.01, 0.03, 0.0003, 0.0001], "skill": "prepare"}', "is a theta file of the 'prepare' skill"),
    ],
)
def test_every_kind_of_broken_theta_file_is_named_with_the_problem_and_the_remedy(models_copy, text, problem):
    path = models_copy / "theta" / "iiwa" / "hit.json"
    path.write_text(text)
    with pytest.raises(
        ArtifactError,
        match=rf"{path}: {problem}.*expected a JSON object with a 'theta' list of 4 "
        rf"numbers.*{REMEDY}",
    ):
        MakeSkill(Skill.HIT, "iiwa", 0.02)


def test_the_shipped_artifacts_load_cleanly():
    for skill in (Skill.HIT, Skill.PREPARE):
        theta, _ = load_tuning(skills.default_theta_path("iiwa", skill), skill)
        assert len(theta) == 4
    for skill in (Skill.HOME, Skill.DEFEND, Skill.COUNTER_ATTACK):
        assert MakeSkill(skill, "iiwa", 0.02).policy.path == skills.default_policy_path("iiwa", skill)


def _run_dir(tmp_path, artifact_name, config):
    run = tmp_path / "run"
    run.mkdir()
    (run / "config.yaml").write_text(json.dumps(config))  # JSON is YAML
    for name in ("progress.csv", "learning_curve.png", "summary.json"):
        (run / name).write_text("x")
    return run, run / artifact_name


def test_ship_checks_a_policy_before_writing_anything(tmp_path):
    from airhockey.training.artifacts import ShipRun

    run, policy = _run_dir(tmp_path, "policy.pt", {"task": "defend", "robot": "iiwa"})
    policy.write_bytes(b"garbage")
    models = tmp_path / "models"
    with pytest.raises(ArtifactError, match=rf"{policy}: cannot be read as a torch checkpoint"):
        ShipRun(run, destination_root=models)
    _good_policy(obs=10, act=3).save(policy)
    with pytest.raises(ArtifactError, match="the policy maps 10 -> 3 values"):
        ShipRun(run, destination_root=models)
    assert not models.exists()  # nothing written
    _good_policy().save(policy)
    assert ShipRun(run, destination_root=models) == models / "policies" / "iiwa" / "defend.pt"
    assert json.loads((models / "policies" / "shipped.json").read_text()) == {"iiwa": ["defend.pt"]}


def test_ship_checks_a_theta_file_before_writing_anything(tmp_path):
    from airhockey.training.artifacts import ShipRun

    run, theta = _run_dir(tmp_path, "theta.json", {"skill": "hit", "robot": "iiwa"})
    theta.write_text('{"theta": [0.01, 0.03, 0.0003')
    models = tmp_path / "models"
    with pytest.raises(ArtifactError, match=rf"{theta}: is not valid JSON"):
        ShipRun(run, destination_root=models)
    theta.write_text(json.dumps({"skill": "hit", "robot": "planar", "theta": [0.01, 0.03, 3e-4, 1e-4]}))
    with pytest.raises(ArtifactError, match="is a theta file of the 'planar' robot"):
        ShipRun(run, destination_root=models)
    assert not models.exists()
    theta.write_text(json.dumps({"skill": "hit", "robot": "iiwa", "theta": [0.01, 0.03, 3e-4, 1e-4]}))
    assert ShipRun(run, destination_root=models) == models / "theta" / "iiwa" / "hit.json"
    (models / "theta" / "shipped.json").write_text('{"iiwa": ["prepare.json"], "planar": ["hit.json"]}')
    ShipRun(run, destination_root=models)  # added to what is listed
    assert json.loads((models / "theta" / "shipped.json").read_text()) == {
        "iiwa": ["hit.json", "prepare.json"],
        "planar": ["hit.json"],
    }
