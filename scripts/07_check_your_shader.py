"""07: check your own shader. A student's lighting.glsl whose specular term has no
[N.L > 0] gate is checked against glshade's NumPy reference over the corpus of hard
cases (SPEC section 5) in flat, Gouraud and Phong shading; the check names the mistake,
writes a report (images, reference, heat-maps, index.html) and this figure of its
failing cases: the submission, the reference and their difference."""

import argparse
from pathlib import Path

import numpy as np
from PIL import Image as PILImage
from PIL import ImageDraw, ImageFont

from glshade.check import run_check
from glshade.compare import heatmap
from glshade.image import write_png
from glshade.mistakes import MISTAKES
from glshade.model import ShadingModel

parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
parser.add_argument("--out", type=Path, default=Path("out/examples"))
out = parser.parse_args().out

student = out / "student_lighting.glsl"
student.parent.mkdir(parents=True, exist_ok=True)
student.write_text(next(m for m in MISTAKES if m.name == "no_specular_gate").glsl())
result = run_check(ShadingModel.from_file(student), report=out / "07_report")
print(result.summary())

failing = [r for r in result.results if r.images is not None][:3]
cell, label_h = 160, 24
figure = PILImage.new("RGB", (3 * cell, len(failing) * (cell + label_h)), "white")
draw = ImageDraw.Draw(figure)
font = ImageFont.load_default()
for i, r in enumerate(failing):
    mine, ref = r.images
    panels = {
        "yours": mine.to_uint8(),
        "reference": ref.to_uint8(),
        "|difference|": heatmap(mine, ref),
    }
    for j, (name, pixels) in enumerate(panels.items()):
        tile = PILImage.fromarray(pixels).resize((cell, cell), PILImage.Resampling.NEAREST)
        y = i * (cell + label_h)
        figure.paste(tile, (j * cell, y + label_h))
        text = f"{r.key}: {name}" if j == 0 else name
        draw.text((j * cell + 4, y + 6), text, fill="black", font=font)
print(write_png(out / "07_check_report.png", np.asarray(figure)))
