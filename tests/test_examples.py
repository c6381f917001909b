"""The notebooks under examples/ run from top to bottom (executed by
nbclient in a fresh kernel), so that they cannot go stale."""

import json
import pathlib
import sys

import nbclient
import nbformat
import pytest

EXAMPLES = pathlib.Path(__file__).parents[1] / 'examples'


def outputs(notebook, kind: str) -> list:
  """Every output of ``kind`` (a MIME type) in the executed notebook."""
  return [output['data'][kind] for cell in notebook.cells
          if cell.cell_type == 'code' for output in cell.outputs
          if kind in output.get('data', {})]


def this_python_kernel(tmp_path, monkeypatch) -> str:
  """The name of a Jupyter kernel that runs this test's own Python (the one
  with centipede installed), whatever kernels the machine has."""
  spec = tmp_path / 'kernels' / 'centipede-test'
  spec.mkdir(parents=True)
  (spec / 'kernel.json').write_text(json.dumps({
      'argv': [sys.executable, '-m', 'ipykernel_launcher', '-f',
               '{connection_file}'],
      'display_name': 'centipede tests', 'language': 'python'}))
  monkeypatch.setenv('JUPYTER_PATH', str(tmp_path))
  return spec.name


@pytest.mark.slow
def test_the_replay_notebook_draws_the_gait_and_shows_the_video(
    tmp_path, monkeypatch):
  # The committed headline run, on a trial of 60 control steps (1 s), in
  # the engine c: the notebook's cells are the subject, not MJX's compile.
  monkeypatch.setenv('CENTIPEDE_EXAMPLE_STEPS', '60')
  monkeypatch.setenv('CENTIPEDE_EXAMPLE_ENGINE', 'c')
  monkeypatch.setenv('TMPDIR', str(tmp_path))  # the notebook's files
  notebook = nbformat.read(EXAMPLES / 'replay.ipynb', as_version=4)
  nbclient.NotebookClient(
      notebook, timeout=900,
      kernel_name=this_python_kernel(tmp_path, monkeypatch),
      resources={'metadata': {'path': str(EXAMPLES)}}).execute()
  text = ''.join(output.get('text', '') for cell in notebook.cells
                 if cell.cell_type == 'code' for output in cell.outputs)
  assert "8 segments, 60 steps, engine 'c', oscillator" in text  # config
  assert '8 segments, 60 steps: fitness' in text  # the replay's figures
  assert 'gait: duty factor' in text
  assert len(outputs(notebook, 'image/png')) == 1
  videos = outputs(notebook, 'text/html')
  assert len(videos) == 1 and '<video' in videos[0]
  assert 'base64' in videos[0]  # embedded, so the notebook plays anywhere
  written = {path.name for path in tmp_path.glob('centipede-replay-*/*')}
  assert written == {'gait.png', 'trial.mp4'}


def test_the_committed_notebook_shows_its_pictures_and_installs_itself():
  """The repository shows the notebook's outputs (its gait diagram and its
  video, as run), and its first code cell installs the package where it
  is missing (a notebook opened outside a checkout)."""
  notebook = nbformat.read(EXAMPLES / 'replay.ipynb', as_version=4)
  first = next(cell for cell in notebook.cells if cell.cell_type == 'code')
  assert "find_spec('centipede') is None" in first.source
  assert "'pip', 'install'" in first.source
  assert len(outputs(notebook, 'image/png')) == 1
  [video] = outputs(notebook, 'text/html')
  assert '<video' in video and 'base64' in video
