"""``python -m centipede.evaluate`` and ``centipede.view`` on a tiny run.

The run directory is made by hand (2 segments, 60 steps, the paper
baseline's genome, a short log) so that no training is needed. Its body
runs in the engine c, which starts at once: the command's flags, files and
pictures are the subject here (an MJX replay's physics is held to C
MuJoCo's in test_reference.py).
"""

import json
import pathlib
import sys

import numpy as np
import pytest

from centipede import analysis
from centipede import evaluate
from centipede import render
from centipede import rundir
from centipede import view
from centipede.config import BodySpec, RunConfig, TaskSpec
from centipede.trial import Trajectory

BASELINE = pathlib.Path(__file__).parents[1] / 'experiments' / 'paper_baseline'


@pytest.fixture(scope='module')
def run_dir(tmp_path_factory):
  path = tmp_path_factory.mktemp('run')
  rundir.write_config(path, RunConfig(body=BodySpec(n_segments=2,
                                                    engine='c'),
                                      task=TaskSpec(n_steps=60)))
  rundir.save_best_genome(path, np.load(BASELINE / rundir.BEST_GENOME))
  rundir.write_log(path, [
      {'generation': str(g), 'best': str(100.0 - g), 'mean': str(110.0 - g),
       'worst': str(120.0), 'unstable': '0', 'wall_s': str(float(g))}
      for g in range(5)])
  return path


@pytest.fixture(scope='module')
def evaluated(run_dir):
  assert evaluate.main([str(run_dir)]) == 0
  out = run_dir / 'eval'
  return out, json.loads((out / 'evaluation.json').read_text())


def test_evaluation_json_holds_the_trial_figures(evaluated):
  _, figures = evaluated
  assert (figures['n_segments'], figures['n_steps']) == (2, 60)
  assert np.isfinite(figures['fitness']) and not figures['unstable']
  assert figures['moved_toward_light_m'] == pytest.approx(
      figures['start_distance_m'] - figures['final_distance_m'])
  assert figures['mean_speed_toward_light_m_s'] == pytest.approx(
      figures['moved_toward_light_m'] / figures['duration_s'])
  assert figures['duration_s'] == pytest.approx(1.0)
  assert 0 < figures['body_height_m']['mean'] < 0.2
  gait = figures['gait']
  for side in 'LR':
    assert len(gait[side]['duty_factor']) == 2
    assert all(0 <= d <= 1 for d in gait[side]['duty_factor'])
    assert gait[side]['wave']['direction'] in ('retrograde', 'direct', 'none')
    # Stance is the touching steps that stand: never more than contact.
    assert all(stance <= contact for stance, contact in zip(
        gait[side]['duty_factor'], gait[side]['contact_duty_factor'],
        strict=True))
  assert 0 <= gait['torso_contact_fraction'] <= 1
  assert figures['analysis_version'] == analysis.ANALYSIS_VERSION
  assert gait['slip_threshold_m_s'] >= 0.005
  assert gait['dragging'] == (gait['strides_per_leg'] < 1)
  assert figures['leg_turns_per_s'] >= 0
  assert figures['contact_slip_median_m_s'] >= 0
  assert figures['forward_slide_fraction'] is None or (
      0 <= figures['forward_slide_fraction'] <= 1)


def test_pictures_are_png_files(evaluated):
  out, _ = evaluated
  for name in ('gait.png', 'fitness.png'):
    data = (out / name).read_bytes()
    assert data.startswith(b'\x89PNG\r\n\x1a\n') and len(data) > 5000, name


def test_the_gait_diagram_draws_the_stance_the_figures_read(run_dir):
  from centipede import gait
  from centipede.replay import replay_trial
  config = rundir.read_config(run_dir)
  score, trajectory = replay_trial(
      np.load(run_dir / rundir.BEST_GENOME), config)
  stance = analysis.stance(config, trajectory)
  figures = analysis.measure(config, score, trajectory)['gait']
  assert stance.shape == trajectory.leg_contact.shape
  assert stance.mean() == pytest.approx(figures['mean_duty_factor'])
  contact = gait.fill_gaps(trajectory.leg_contact)
  assert not (stance & ~contact).any() and (contact & ~stance).any()


def test_the_video_moves(evaluated):
  import imageio.v2 as imageio
  out, _ = evaluated
  frames = np.stack(imageio.mimread(out / 'trial.mp4'))
  assert frames.shape[0] == 30 and frames.shape[-1] == 3  # 1 s at 30 fps
  assert frames.std() > 5  # not a blank picture
  assert np.abs(frames[0].astype(int) - frames[-1].astype(int)).mean() > 0.5


@pytest.mark.slow
def test_transfer_to_fifty_segments(run_dir):
  assert evaluate.main([str(run_dir), '--segments', '50', '--steps', '10',
                        '--video', 'none']) == 0
  out = run_dir / 'eval-N50-T10'
  figures = json.loads((out / 'evaluation.json').read_text())
  assert (figures['n_segments'], figures['n_steps']) == (50, 10)
  assert len(figures['gait']['R']['duty_factor']) == 50
  assert np.isfinite(figures['fitness'])
  assert (out / 'gait.png').stat().st_size > 5000
  assert not (out / 'trial.mp4').exists()


@pytest.mark.slow
def test_config_overrides_change_the_replayed_trial(run_dir):
  assert evaluate.main([str(run_dir), '--steps', '10', '--set',
                        'body.friction=0.5', '--video', 'none']) == 0
  figures = json.loads(
      (run_dir / 'eval-T10-custom' / 'evaluation.json').read_text())
  assert figures['trial']['body']['friction'] == 0.5
  assert figures['trial']['body']['n_segments'] == 2  # the run's own
  assert figures['n_steps'] == 10


def test_a_replay_refuses_to_change_what_made_the_genome(run_dir, capsys):
  assert evaluate.main([str(run_dir), '--set', 'ga.population_size=8',
                        '--set', 'controller.n_hidden=5']) == 2
  assert capsys.readouterr().err == (
      'centipede.evaluate: error: only the trial (body.*, task.*) can change '
      'in a replay: controller.n_hidden 20 vs 5; ga.population_size 20 vs 8\n')


def test_gif_frames_are_written(tmp_path):
  import imageio.v2 as imageio
  frames = np.zeros((3, 16, 24, 3), np.uint8)
  frames[1] = 255
  render.write_video(frames, tmp_path / 'a.gif', fps=10)
  read = np.stack(imageio.mimread(tmp_path / 'a.gif'))
  assert read.shape[0] == 3 and read[1].mean() > read[0].mean()
  with pytest.raises(ValueError, match=r"video must be .mp4 or .gif, got 'a.avi'"):
    render.write_video(frames, tmp_path / 'a.avi', fps=10)


@pytest.mark.parametrize('make_args, message', [
    (lambda run, tmp: [str(tmp)], 'no config.json there (not a run directory)'),
    (lambda run, tmp: [str(run), '--genome', str(tmp / 'none.npy')],
     "none.npy: cannot read it: No such file or directory"),
    (lambda run, tmp: [str(run), '--segments', '0'],
     'argument --segments: must be >= 1, got 0'),
])
def test_bad_input_is_one_line(run_dir, tmp_path, capsys, make_args, message):
  assert evaluate.main(make_args(run_dir, tmp_path)) == 2
  err = capsys.readouterr().err
  assert err.startswith('centipede.evaluate: error: ') and message in err
  assert err.count('\n') == 1


NOT_A_GENOME = ('a genome is a NumPy .npy file of float[422], as train '
                'writes to best_genome.npy')


@pytest.mark.parametrize('write, got', [
    (lambda path: np.save(path, np.zeros(10, np.float32)),
     ', got float32[10]'),
    (lambda path: np.save(path, np.zeros(422, np.int32)), ', got int32[422]'),
    (lambda path: np.savez(path.open('wb'), genome=np.zeros(422)),
     ', got a .npz archive'),
    (lambda path: np.save(path, np.array([{'a': 1}], dtype=object)), ''),
    (lambda path: path.write_text('0.1 0.2 0.3\n'), ''),
    (lambda path: path.write_bytes(b''), ''),
    (lambda path: path.write_bytes(b'PK\x03\x04 not a zip'), ''),
])
def test_a_file_that_is_not_a_genome_is_named_in_one_line(
    run_dir, tmp_path, capsys, write, got):
  path = tmp_path / 'genome.npy'
  write(path)
  assert evaluate.main([str(run_dir), '--genome', str(path)]) == 2
  assert capsys.readouterr().err == (
      f'centipede.evaluate: error: --genome {path}: not a genome{got} '
      f'({NOT_A_GENOME})\n')


def test_view_of_a_directory_that_is_not_a_run_says_so_before_the_screen(
    tmp_path, capsys, monkeypatch):
  monkeypatch.delenv('DISPLAY', raising=False)
  monkeypatch.delenv('WAYLAND_DISPLAY', raising=False)
  monkeypatch.setattr(sys, 'platform', 'linux')
  assert view.main([str(tmp_path)]) == 2
  assert capsys.readouterr().err == (
      f'centipede.view: error: {tmp_path}: no config.json there (not a run '
      'directory)\n')


def test_view_without_a_screen_says_so(run_dir, capsys, monkeypatch):
  monkeypatch.delenv('DISPLAY', raising=False)
  monkeypatch.delenv('WAYLAND_DISPLAY', raising=False)
  monkeypatch.setattr(sys, 'platform', 'linux')
  assert view.main([str(run_dir)]) == 2
  assert capsys.readouterr().err == (
      'centipede.view: error: no screen here (DISPLAY is not set); for a '
      f'video run: python -m centipede.evaluate {run_dir}\n')


def test_the_gait_is_measured_while_the_head_travels():
  """analysis.while_travelling cuts a trial at the first step by which the
  head has come the share of the way to its closest approach to the light
  (measure then reads that part only): share 1 ends it at the closest
  approach; a bad share is refused. measure_while_travelling measures
  that part and says how much it measured."""
  from centipede.replay import replay_trial
  config = RunConfig(body=BodySpec(n_segments=2, engine='reference'),
                     task=TaskSpec(n_steps=60))
  score, trajectory = replay_trial(
      np.load(BASELINE / rundir.BEST_GENOME), config)
  distance = np.asarray(trajectory.light_distance)
  closest = config.task.light_distance - distance.min()
  assert closest > 0  # it moves toward the light
  cut_config, cut = analysis.while_travelling(config, trajectory, 0.5)
  first = cut_config.task.n_steps
  assert 0 < first < 60 and all(len(field) == first for field in cut)
  assert config.task.light_distance - distance[:first].min() < 0.5 * closest
  assert config.task.light_distance - distance[first] >= 0.5 * closest
  figures = analysis.measure(cut_config, float(score), cut)
  assert figures['n_steps'] == first
  assert figures['moved_toward_light_m'] < 0.5 * closest
  travelling = analysis.measure_while_travelling(config, float(score),
                                                 trajectory, 0.5)
  assert travelling == {**figures, 'travel_share': 0.5,
                        'travel_s': first * config.body.control_dt}
  assert analysis.measure_while_travelling(
      config, float(score), trajectory, None) == analysis.measure(
          config, float(score), trajectory)
  nearest = int(np.argmin(distance))  # the first step at the minimum
  assert nearest > first
  to_closest, _ = analysis.while_travelling(config, trajectory, 1.0)
  assert to_closest.task.n_steps == nearest
  # A head that is that far within the first step: the whole trial, which
  # measure can read (a slide's speed needs two steps).
  jump = trajectory._replace(light_distance=np.concatenate(
      [distance[:1], np.full(59, distance.min())]))
  whole, kept = analysis.while_travelling(config, jump, 0.9)
  assert whole is config and len(kept.qpos) == 60
  assert analysis.measure(whole, float(score), kept)['n_steps'] == 60
  for bad in (0.0, 1.5):
    with pytest.raises(ValueError, match='share'):
      analysis.while_travelling(config, trajectory, bad)


def test_a_forward_swing_is_a_foot_outrunning_the_head():
  """analysis.forward_swing_contact_fraction: of the steps in which a foot
  moves along the head's travel farther than the head, the share it ends on
  the floor; a planted foot never swings forward; None without travel or
  without a forward swing."""
  steps, dt = 40, BodySpec().control_dt
  head = np.zeros((steps, 3))
  head[:, 1] = -0.3 * dt * np.arange(steps)  # the head travels along -y
  centres = np.zeros((steps, 1, 2, 3))
  centres[:, 0, 0, 1] = -0.6 * dt * np.arange(steps)  # swings forward
  contact = np.ones((steps, 1, 2), bool)  # the right foot planted
  contact[:20, 0, 0] = False  # the left one in the air for 20 steps
  fraction = analysis.forward_swing_contact_fraction
  assert fraction(head, centres, contact) == pytest.approx(20 / 39)
  assert fraction(head, np.zeros_like(centres), contact) is None
  assert fraction(np.zeros((steps, 3)), centres, contact) is None


def test_forward_slides_are_those_along_the_heads_travel():
  """analysis.forward_slide_fraction: of the touching feet that slide, the
  share whose contact point moves the way the head travelled; standing and
  lifted feet do not count; None without a slide or without travel."""
  from centipede import gait
  steps, dt = 40, BodySpec().control_dt
  head = np.zeros((steps, 3))
  head[:, 1] = -0.3 * dt * np.arange(steps)  # the head travels along -y
  centres = np.zeros((steps, 1, 2, 3))
  centres[:, 0, 0, 1] = -0.2 * dt * np.arange(steps)  # slides with it
  centres[:, 0, 1, 1] = 0.2 * dt * np.arange(steps)   # slides against it
  rotations = np.broadcast_to(np.eye(3), (steps, 1, 2, 3, 3))
  contact = np.ones((steps, 1, 2), bool)
  contact[:10, 0, 1] = False  # in the air: its slides are not counted
  trajectory = Trajectory(head, None, None, contact, None, None, None, None)
  config = RunConfig(body=BodySpec(n_segments=1))
  threshold = analysis.slip_threshold(trajectory, dt)

  def fraction(centres, head):
    parts = analysis.Kinematics(np.zeros((steps, 1)), centres, rotations)
    velocity = analysis.contact_velocity(config, parts)
    sliding = gait.sliding_steps(contact, np.linalg.norm(velocity, axis=-1),
                                 threshold)
    return analysis.forward_slide_fraction(head, velocity, sliding)

  assert fraction(centres, head) == pytest.approx(40 / 70)
  assert fraction(np.zeros_like(centres), head) is None  # feet standing
  assert fraction(centres, np.zeros((steps, 3))) is None  # no travel
