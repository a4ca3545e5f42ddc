#!/usr/bin/env python3
"""Builds the two tiny ONNX models that guider's ONNX cue tests run (issue 7).

    python3 tests/onnx/make_models.py OUT_DIR [--verify]

Writes, deterministically (same bytes on every run):

* ``OUT_DIR/u2net_tiny.onnx``: a U²-Net-shaped model. Input ``input.1`` float
  [1, 3, 320, 320]; seven outputs ``d0`` .. ``d6``, each float [1, 1, 320, 320].
  ``d0 = sigmoid(conv3x3(x))`` with fixed, non-trivial weights (3 → 1 channels, padding 1,
  bias), so the map varies across any non-uniform image; ``d{i} = sigmoid(conv3x3(x) · (1 + i/4))``
  for i = 1..6 (the side outputs, which guider ignores). Opset 17.
* ``OUT_DIR/fastsam_tiny.onnx``: a FastSAM-shaped (YOLOv8-seg) model. Input ``images`` float
  [1, 3, 320, 320]; outputs ``output0`` float [1, 37, 2100] (cx, cy, w, h in input pixels; one
  class confidence; 32 mask coefficients; 2100 anchors as YOLOv8 has at 320: 40² + 20² + 10²) and
  ``output1`` float [1, 32, 80, 80] (prototypes). Both are constants plus 0 · mean(images), so
  they do not depend on the image. They encode five rectangular masks for a 500×300 image
  (letterboxed into 320×320: scale 0.64, 64 rows of padding above and below): three that the
  paper's filters keep, one of confidence 0.3 (dropped by τ_conf = 0.4, or already by the
  detector threshold at FastSAM's conf = 0.4) and one covering the whole image (dropped for
  covering more than 25 %), plus a near-duplicate of the first that NMS (IoU 0.9) suppresses.
* ``OUT_DIR/fastsam_tiny.json``: the truth for the Rust tests (see ``truth`` below): each mask's
  anchor, confidence, box (input and image pixels), its rectangle in image pixels
  ``[x0, y0, x1, y1)`` (end exclusive) that FastSAM post-processing with retina masks recovers
  exactly, a prompt pixel inside it, the expected verdict, and prompts that lie in no mask but
  the whole-image one (so they select only a mask the area filter drops: F stays empty).

How a rectangle is encoded: prototype k is +1 on a band of the 80×80 grid (rows or columns) and
−1 elsewhere; mask k has coefficient 2 on prototype k and 0 on the others (the other prototypes
hold seeded noise). The image occupies grid rows 16..64 (gain 80/500 = 0.16), so one cell spans
6.25 image pixels, and since a band is one-dimensional the bilinearly interpolated logit changes
sign exactly on its cell edges: rows [16 + gy0, 16 + gy1) give image rows [6.25·gy0, 6.25·gy1),
columns [gx0, gx1) image columns [6.25·gx0, 6.25·gx1). (A two-dimensional block would have its
corners rounded off by the interpolation.) The box crop gives the other two edges: pixels with
x1 ≤ x < x2, so a box edge at k − 0.5 image pixels is an exact pixel edge. Box edges stay more than
20 input pixels from the left and right border (FastSAM snaps nearer edges to the border).

``--verify`` runs both models with onnxruntime (``pip install onnxruntime==1.32.0``) and prints
their output names and shapes.
"""

import argparse
import json
import math
import os
import sys

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

OPSET = 17
IR_VERSION = 8  # readable by every onnxruntime since 1.10

# --- FastSAM truth ---------------------------------------------------------------------------
INPUT = 320
GRID = 80
NM = 32
ANCHORS = 2100
IMAGE_W, IMAGE_H = 500, 300
SCALE = 0.64  # min(320/500, 320/300)
PAD_Y = 64  # (320 - 192) / 2
CELL = 6.25  # image pixels per grid cell (1 / 0.16)
ROW0 = 16  # first grid row of the image: (80 - 300·0.16) / 2

# name, anchor, confidence, band, box in image pixels, expected verdict. A band is
# ("rows", gy0, gy1) (grid rows 16 + gy0 .. 16 + gy1, every column), ("cols", gx0, gx1) (every
# row) or ("all",); the band gives two edges of the rectangle, the box crop the other two.
MASKS = [
    ("m0", 17, 0.9, ("rows", 4, 20), [49.5, 9.5, 149.5, 139.5], "kept"),
    ("m1", 400, 0.8, ("cols", 40, 56), [240.0, 99.5, 360.0, 199.5], "kept"),
    ("m2", 1234, 0.7, ("rows", 28, 44), [399.5, 165.0, 449.5, 285.0], "kept"),
    ("low", 1800, 0.3, ("cols", 20, 32), [115.0, 174.5, 210.0, 249.5], "low_confidence"),
    ("huge", 2099, 0.95, ("all",), [0.0, 0.0, 500.0, 300.0], "too_large"),
]
# A near-duplicate of m0 (IoU 0.99) with a lower score: NMS at IoU 0.9 suppresses it.
DUPLICATE = ("m0_dup", 18, 0.85, "m0", [50.5, 9.5, 149.5, 139.5])
# Prompts inside no mask but the whole-image one (which the area filter drops): F stays empty.
PROMPTS_ONLY_IN_HUGE = [[220.0, 50.0], [10.0, 290.0], [480.0, 20.0]]


def to_input(b):
    return [b[0] * SCALE, b[1] * SCALE + PAD_Y, b[2] * SCALE, b[3] * SCALE + PAD_Y]


def fastsam_tensors():
    rng = np.random.default_rng(20260713)
    protos = rng.uniform(-1.0, 1.0, size=(1, NM, GRID, GRID)).astype(np.float32)
    out0 = np.zeros((1, 5 + NM, ANCHORS), dtype=np.float32)
    # Background anchors: small boxes, score 0.01 (below any threshold), noise coefficients.
    out0[0, 0] = rng.uniform(40, 280, ANCHORS)
    out0[0, 1] = rng.uniform(80, 240, ANCHORS)
    out0[0, 2] = rng.uniform(4, 30, ANCHORS)
    out0[0, 3] = rng.uniform(4, 30, ANCHORS)
    out0[0, 4] = 0.01
    out0[0, 5:] = rng.uniform(-1, 1, (NM, ANCHORS))

    def put(anchor, conf, box_image, k):
        x1, y1, x2, y2 = to_input(box_image)
        out0[0, 0:4, anchor] = [(x1 + x2) / 2, (y1 + y2) / 2, x2 - x1, y2 - y1]
        out0[0, 4, anchor] = conf
        out0[0, 5:, anchor] = 0.0
        out0[0, 5 + k, anchor] = 2.0

    truth = []
    for k, (name, anchor, conf, band, box, verdict) in enumerate(MASKS):
        protos[0, k] = -1.0
        if band[0] == "rows":
            protos[0, k, ROW0 + band[1]:ROW0 + band[2], :] = 1.0
            # x from the box: pixels x with x1 <= x < x2; y from the band's cell edges.
            rect = [math.ceil(box[0]), int(band[1] * CELL), math.ceil(box[2]), int(band[2] * CELL)]
        elif band[0] == "cols":
            protos[0, k, :, band[1]:band[2]] = 1.0
            rect = [int(band[1] * CELL), math.ceil(box[1]), int(band[2] * CELL), math.ceil(box[3])]
        else:
            protos[0, k] = 1.0
            rect = [0, 0, IMAGE_W, IMAGE_H]
        put(anchor, conf, box, k)
        truth.append({
            "name": name,
            "anchor": anchor,
            "confidence": float(np.float32(conf)),
            "box_input_xyxy": [float(v) for v in np.float32(to_input(box))],
            "box_image_xyxy": box,
            "rect_image": rect,
            "pixels": (rect[2] - rect[0]) * (rect[3] - rect[1]),
            "prompt_inside": [(rect[0] + rect[2]) / 2 + 0.3, (rect[1] + rect[3]) / 2 - 0.2],
            "expected": verdict,
        })
    name, anchor, conf, of, box = DUPLICATE
    put(anchor, conf, box, 0)
    # The huge mask's prompt would fall inside m0..m2 too; point it at a free spot.
    truth[4]["prompt_inside"] = [220.0, 50.0]
    return out0, protos, truth, {"name": name, "anchor": anchor, "confidence": float(np.float32(conf)),
                                 "duplicate_of": of, "box_image_xyxy": box}


def make_model(nodes, inputs, outputs, initializers, name):
    graph = helper.make_graph(nodes, name, inputs, outputs, initializer=initializers)
    model = helper.make_model(graph, producer_name="guider tests/onnx/make_models.py",
                              opset_imports=[helper.make_opsetid("", OPSET)])
    model.ir_version = IR_VERSION
    onnx.checker.check_model(model, full_check=True)
    return model


def u2net_model():
    rng = np.random.default_rng(7)
    w = rng.normal(0.0, 1.0, size=(1, 3, 3, 3)).astype(np.float32)
    # A fixed edge-like pattern on top of the noise: the map depends on local structure.
    w[0, :, 1, 1] += 2.0
    w[0, 0, 0, :] -= 1.0
    b = np.array([-0.5], dtype=np.float32)
    inits = [numpy_helper.from_array(w, "conv_w"), numpy_helper.from_array(b, "conv_b")]
    nodes = [helper.make_node("Conv", ["input.1", "conv_w", "conv_b"], ["conv"],
                              kernel_shape=[3, 3], pads=[1, 1, 1, 1]),
             helper.make_node("Sigmoid", ["conv"], ["d0"])]
    for i in range(1, 7):
        inits.append(numpy_helper.from_array(np.array(1.0 + i / 4.0, dtype=np.float32), f"k{i}"))
        nodes.append(helper.make_node("Mul", ["conv", f"k{i}"], [f"s{i}"]))
        nodes.append(helper.make_node("Sigmoid", [f"s{i}"], [f"d{i}"]))
    x = helper.make_tensor_value_info("input.1", TensorProto.FLOAT, [1, 3, 320, 320])
    outs = [helper.make_tensor_value_info(f"d{i}", TensorProto.FLOAT, [1, 1, 320, 320])
            for i in range(7)]
    return make_model(nodes, [x], outs, inits, "u2net_tiny")


def fastsam_model(out0, protos):
    inits = [numpy_helper.from_array(out0, "c_output0"),
             numpy_helper.from_array(protos, "c_output1"),
             numpy_helper.from_array(np.array(0.0, dtype=np.float32), "zero")]
    nodes = [helper.make_node("ReduceMean", ["images"], ["mean"], keepdims=0),
             helper.make_node("Mul", ["mean", "zero"], ["z"]),
             helper.make_node("Add", ["c_output0", "z"], ["output0"]),
             helper.make_node("Add", ["c_output1", "z"], ["output1"])]
    x = helper.make_tensor_value_info("images", TensorProto.FLOAT, [1, 3, INPUT, INPUT])
    outs = [helper.make_tensor_value_info("output0", TensorProto.FLOAT, [1, 5 + NM, ANCHORS]),
            helper.make_tensor_value_info("output1", TensorProto.FLOAT, [1, NM, GRID, GRID])]
    return make_model(nodes, [x], outs, inits, "fastsam_tiny")


def verify(out_dir, out0, protos):
    try:
        import onnxruntime as ort
    except ImportError:
        sys.exit("--verify needs onnxruntime: python3 -m pip install onnxruntime==1.32.0")
    print(f"onnxruntime {ort.__version__}")
    x = np.random.default_rng(1).uniform(0, 1, (1, 3, 320, 320)).astype(np.float32)
    for name, feed in [("u2net_tiny.onnx", "input.1"), ("fastsam_tiny.onnx", "images")]:
        s = ort.InferenceSession(os.path.join(out_dir, name), providers=["CPUExecutionProvider"])
        res = s.run(None, {feed: x})
        shapes = ", ".join(f"{o.name} {list(r.shape)}" for o, r in zip(s.get_outputs(), res))
        print(f"{name}: input {feed} {list(x.shape)} -> {shapes}")
        if name.startswith("fastsam"):
            assert np.array_equal(res[0], out0) and np.array_equal(res[1], protos)
        else:
            assert res[0].min() < 0.2 and res[0].max() > 0.8, "d0 should vary across the image"
    # Re-derive every rectangle with a NumPy transcription of Ultralytics scale_boxes +
    # process_mask_native (logits, unpad, bilinear align_corners=False, crop_mask, > 0).
    truth = json.load(open(os.path.join(out_dir, "fastsam_tiny.json")))
    for m in truth["masks"]:
        a = m["anchor"]
        coeffs = out0[0, 5:, a]
        logits = np.tensordot(coeffs, protos[0], axes=1)[ROW0:GRID - ROW0, :]  # unpad rows
        def src(n_out, n_in):
            r = np.maximum((np.arange(n_out) + 0.5) * (n_in / n_out) - 0.5, 0.0)
            i0 = np.minimum(r.astype(int), n_in - 1)
            return i0, np.minimum(i0 + 1, n_in - 1), r - i0
        y0, y1, ly = src(IMAGE_H, logits.shape[0])
        x0, x1, lx = src(IMAGE_W, logits.shape[1])
        up = ((1 - ly)[:, None] * ((1 - lx) * logits[y0][:, x0] + lx * logits[y0][:, x1])
              + ly[:, None] * ((1 - lx) * logits[y1][:, x0] + lx * logits[y1][:, x1]))
        cx, cy, w, h = out0[0, :4, a]
        b = np.array([cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2]) - [0, PAD_Y, 0, PAD_Y]
        b = np.clip(b / SCALE, 0, [IMAGE_W, IMAGE_H, IMAGE_W, IMAGE_H])
        xs, ys = np.arange(IMAGE_W), np.arange(IMAGE_H)[:, None]
        mask = (up > 0) & (xs >= b[0]) & (xs < b[2]) & (ys >= b[1]) & (ys < b[3])
        r = m["rect_image"]
        want = np.zeros_like(mask)
        want[r[1]:r[3], r[0]:r[2]] = True
        assert np.array_equal(mask, want), (m["name"], mask.sum(), want.sum())
    print("verified (NumPy process_mask_native recovers every rect_image)")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("out_dir")
    ap.add_argument("--verify", action="store_true", help="run both models with onnxruntime")
    args = ap.parse_args()
    os.makedirs(args.out_dir, exist_ok=True)
    onnx.save(u2net_model(), os.path.join(args.out_dir, "u2net_tiny.onnx"))
    out0, protos, masks, dup = fastsam_tensors()
    onnx.save(fastsam_model(out0, protos), os.path.join(args.out_dir, "fastsam_tiny.onnx"))
    truth = {
        "model": "fastsam_tiny.onnx",
        "input": {"name": "images", "width": INPUT, "height": INPUT},
        "outputs": {"output0": [1, 5 + NM, ANCHORS], "output1": [1, NM, GRID, GRID]},
        "image": {"width": IMAGE_W, "height": IMAGE_H},
        "letterbox": {"scale": SCALE, "pad_x": 0, "pad_y": PAD_Y, "new_w": 320, "new_h": 192},
        "note": ("rect_image is recovered exactly with retina_masks = true; with the detector "
                 "threshold conf = 0.4 (FastSAM's default) the mask 'low' is already removed "
                 "before NMS, with conf = 0.25 it reaches the tau_conf filter; 'm0_dup' is "
                 "suppressed by NMS at iou = 0.9"),
        "masks": masks,
        "suppressed": [dup],
        "prompts_only_in_huge": PROMPTS_ONLY_IN_HUGE,
    }
    with open(os.path.join(args.out_dir, "fastsam_tiny.json"), "w") as f:
        json.dump(truth, f, indent=1)
        f.write("\n")
    print(f"wrote u2net_tiny.onnx, fastsam_tiny.onnx, fastsam_tiny.json to {args.out_dir}")
    if args.verify:
        verify(args.out_dir, out0, protos)


if __name__ == "__main__":
    main()
