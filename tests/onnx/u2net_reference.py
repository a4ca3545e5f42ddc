#!/usr/bin/env python3
"""The U²-Net cue computed in Python with onnxruntime, to check guider's `saliency.u2net`.

usage: u2net_reference.py MODEL.onnx IMAGE.npy OUT_S.npy [--d0 OUT_D0.npy] [--tau T --mask OUT_B.npy]

IMAGE.npy holds the RGB image as float32 (H, 3·W), rows of r, g, b triples (what guider's
`npy::write_f32_2d` writes), so that no image library is needed.

Pre-processing as the U²-Net reference code and rembg (docs/paper-notes.md O1): bilinear resize
with half-pixel centres (OpenCV INTER_LINEAR, written out in numpy here so that no OpenCV is
needed), divide by the image's maximum, ImageNet mean and standard deviation, NCHW. The first
output (d0) is resized back to the image size the same way, stretched (S - min)/(max - min + 1e-8)
and written as a float32 (H, W) .npy file. `--d0` also writes the model's raw d0 (h, w) before
any post-processing, `--mask` the mask B = S > τ as float32 0/1 (H, W).

Used by tests/it/onnx.rs (a tiny stand-in model) and tests/it/u2net_real.rs (the real U²-Net-p
and U²-Net weights that scripts/fetch_models.py puts in models/).
"""
import argparse

import numpy as np
import onnxruntime as ort


def resize_bilinear(planes, dw, dh):
    """planes: (C, H, W) float32 -> (C, dh, dw), half-pixel centres, edges clamped."""
    c, h, w = planes.shape

    def taps(d, s):
        f = np.clip((np.arange(d, dtype=np.float64) + 0.5) * s / d - 0.5, 0, s - 1)
        x0 = np.floor(f).astype(np.int64)
        x1 = np.minimum(x0 + 1, s - 1)
        return x0, x1, (f - x0).astype(np.float32)

    x0, x1, fx = taps(dw, w)
    y0, y1, fy = taps(dh, h)
    a = planes[:, y0][:, :, x0] * (1 - fx) + planes[:, y0][:, :, x1] * fx
    b = planes[:, y1][:, :, x0] * (1 - fx) + planes[:, y1][:, :, x1] * fx
    return (a * (1 - fy)[None, :, None] + b * fy[None, :, None]).astype(np.float32)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("model")
    ap.add_argument("image")
    ap.add_argument("out_s")
    ap.add_argument("--d0", help="also write the raw first output d0 (h, w)")
    ap.add_argument("--tau", type=float, default=0.9, help="threshold of --mask (default 0.9)")
    ap.add_argument("--mask", help="also write B = S > tau as float32 0/1")
    args = ap.parse_args()
    model, image, out = args.model, args.image, args.out_s
    sess = ort.InferenceSession(model, providers=["CPUExecutionProvider"])
    inp = sess.get_inputs()[0]
    ih, iw = inp.shape[2], inp.shape[3]
    ih = ih if isinstance(ih, int) and ih > 0 else 320
    iw = iw if isinstance(iw, int) and iw > 0 else 320
    flat = np.load(image).astype(np.float32)
    h, w = flat.shape[0], flat.shape[1] // 3
    rgb = flat.reshape(h, w, 3)
    x = resize_bilinear(rgb.transpose(2, 0, 1), iw, ih)
    x = x / max(float(x.max()), 1e-6)
    mean = np.array([0.485, 0.456, 0.406], dtype=np.float32)[:, None, None]
    std = np.array([0.229, 0.224, 0.225], dtype=np.float32)[:, None, None]
    x = ((x - mean) / std)[None].astype(np.float32)
    d0 = sess.run(None, {inp.name: x})[0][0]  # (1, h, w)
    if args.d0:
        np.save(args.d0, np.ascontiguousarray(d0[0], dtype=np.float32))
    s = resize_bilinear(d0.astype(np.float32), w, h)[0].astype(np.float64)
    s = (s - s.min()) / (s.max() - s.min() + 1e-8)
    s = np.ascontiguousarray(s, dtype=np.float32)
    np.save(out, s)
    if args.mask:
        np.save(args.mask, (s.astype(np.float64) > args.tau).astype(np.float32))


if __name__ == "__main__":
    main()
