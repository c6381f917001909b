"""The README's animation: a run's committed trial video as a small GIF.

    python -m experiments.walking.readme_gif      # the README's, from RUN
    python -m experiments.walking.readme_gif VIDEO GIF

Reads the MP4 that ``python -m centipede.evaluate`` wrote (so the GIF shows
exactly the evaluated trial, replayed on the machine that evaluated it),
crops it to the creature, keeps every third frame (10 frames/s of the 30)
and one palette of 32 colours, and prints the file's size: a browser should
get about 2 MB at most. Needs the viz extra (imageio, and Pillow, which
matplotlib brings).
"""

from __future__ import annotations

import argparse
import pathlib
import sys

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
# The README's: the walking study's closest variant, seed 2.
RUN = HERE / 'runs' / 'combo_coupled_compliant_buehler' / 'seed2'

# (left, top, right, bottom) in the evaluate video's 640 x 360 frames: the
# region the following camera keeps the 8-segment creature in.
CROP = (80, 100, 440, 300)
EVERY = 3
COLOURS = 32


def make_gif(video: pathlib.Path, gif: pathlib.Path) -> int:
  """Writes ``gif`` from ``video``; returns its size in bytes."""
  import imageio.v2 as imageio
  from PIL import Image
  with imageio.get_reader(video) as reader:
    fps = reader.get_meta_data()['fps']
    frames = [Image.fromarray(frame).crop(CROP)
              for index, frame in enumerate(reader) if index % EVERY == 0]
  # One palette for every frame, from the first and the last (the floor,
  # the creature and the light are in both), so that colours do not flicker.
  palette = Image.fromarray(np.concatenate(
      [np.asarray(frames[0]), np.asarray(frames[-1])])).quantize(
          colors=COLOURS, method=Image.Quantize.MEDIANCUT)
  quantized = [frame.quantize(palette=palette, dither=Image.Dither.NONE)
               for frame in frames]
  quantized[0].save(gif, save_all=True, append_images=quantized[1:],
                    duration=round(1000 * EVERY / fps), loop=0,
                    optimize=True)
  return gif.stat().st_size


def main() -> int:
  parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
  parser.add_argument('video', type=pathlib.Path, nargs='?',
                      default=RUN / 'eval' / 'trial.mp4')
  parser.add_argument('gif', type=pathlib.Path, nargs='?',
                      default=HERE / 'walking.gif')
  args = parser.parse_args()
  if not args.video.is_file():
    parser.error(f'{args.video}: no such video')
  size = make_gif(args.video, args.gif)
  print(f'{args.gif}: {size / 1e6:.2f} MB')
  return 0


if __name__ == '__main__':
  sys.exit(main())
