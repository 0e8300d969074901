"""Makes the learned-model reference outputs in this folder (see README.md).

Runs the unmodified MediaPipe .tflite files with Google's own TFLite runtime (PyPI ai-edge-litert,
XNNPACK CPU kernels, which implement MediaPipe's Convolution2DTransposeBias) on inputs cut
deterministically from frame 2 of the synthetic actor.

usage: python make_reference.py ACTOR_DIR MODELS_DIR
"""
import json
import sys
from pathlib import Path

import numpy as np
from PIL import Image
from ai_edge_litert.interpreter import Interpreter

actor, models = Path(sys.argv[1]), Path(sys.argv[2])
here = Path(__file__).resolve().parent
frame = Image.open(actor / "frames" / "frame_0002.png").convert("RGB")
truth = np.array(Image.open(actor / "masks" / "mask_0002.png").convert("L")) > 127


def run(model, rgb):
    it = Interpreter(model_path=str(models / model))
    it.allocate_tensors()
    x = np.asarray(rgb, dtype=np.float32)[None] / 255.0
    it.set_tensor(it.get_input_details()[0]["index"], x)
    it.invoke()
    return [it.get_tensor(d["index"]) for d in it.get_output_details()]


# Selfie: the whole frame squeezed to 256x256 (bilinear), as SelfieSegmenter::mask does.
selfie_in = frame.resize((256, 256), Image.BILINEAR)
selfie_in.save(here / "selfie_input.png")
prob = run("selfie_segmentation.tflite", selfie_in)[0][0, :, :, 0]
Image.fromarray(np.round(prob * 255).astype(np.uint8)).save(here / "selfie_reference.png")

# Selfie landscape: the whole frame resized to the model's 256x144 (width x height).
land_in = frame.resize((256, 144), Image.BILINEAR)
land_in.save(here / "landscape_input.png")
prob_l = run("selfie_segmentation_landscape.tflite", land_in)[0][0, :, :, 0]
Image.fromarray(np.round(prob_l * 255).astype(np.uint8)).save(here / "landscape_reference.png")

# Pose: a square crop 1.5x the true mask's box, centred on it, resized to 256x256.
ys, xs = np.nonzero(truth)
cx, cy = (xs.min() + xs.max()) / 2, (ys.min() + ys.max()) / 2
side = 1.5 * max(xs.max() - xs.min(), ys.max() - ys.min())
box = tuple(int(round(v)) for v in (cx - side / 2, cy - side / 2, cx + side / 2, cy + side / 2))
pose_in = frame.crop(box).resize((256, 256), Image.BILINEAR)
pose_in.save(here / "pose_input.png")
outs = run("pose_landmark_full.tflite", pose_in)
landmarks, presence, seg = outs[0].reshape(39, 5), float(outs[1].ravel()[0]), outs[2][0, :, :, 0]
Image.fromarray(((seg > 0) * 255).astype(np.uint8)).save(here / "pose_segmentation_reference.png")
json.dump(
    {
        "model": "pose_landmark_full.tflite",
        "crop_box_in_frame_2": box,
        "presence": presence,
        "landmarks": [[round(float(v), 4) for v in row] for row in landmarks],
    },
    open(here / "pose_reference.json", "w"),
    indent=1,
)
print("selfie: mean prob %.3f, pixels > 0.5: %d" % (prob.mean(), (prob > 0.5).sum()))
print("landscape: pixels > 0.5: %d" % (prob_l > 0.5).sum())
print("pose: presence %.3f, seg pixels > 0: %d" % (presence, (seg > 0).sum()))
