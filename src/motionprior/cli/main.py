"""`motionprior` command line: a thin dispatcher onto the command groups' tyro CLIs."""

from __future__ import annotations

import os
import sys
from collections.abc import Callable

from motionprior.errors import InputFileError


def _commands() -> dict[str, tuple[str, Callable[[list[str]], int]]]:
    # Imported lazily so `motionprior --help` stays fast and torch loads only when needed.
    def motion(argv: list[str]) -> int:
        from motionprior.cli import motion_cmd

        return motion_cmd.main(argv)

    def data(argv: list[str]) -> int:
        from motionprior.cli import data_cmd

        return data_cmd.main(argv)

    def export(argv: list[str]) -> int:
        from motionprior.cli import onnx_cmd

        return onnx_cmd.main(argv)

    def pose_error(argv: list[str]) -> int:
        from motionprior.cli import motion_cmd

        return motion_cmd.pose_error_main(argv)

    def demo(argv: list[str]) -> int:
        from motionprior.cli import demo_cmd

        return demo_cmd.main(argv)

    def train(argv: list[str]) -> int:
        from motionprior.cli import train_cmd

        return train_cmd.train_main(argv)

    def evaluate(argv: list[str]) -> int:
        from motionprior.cli import train_cmd

        return train_cmd.eval_main(argv)

    def bench(argv: list[str]) -> int:
        from motionprior.cli import bench_cmd

        return bench_cmd.main(argv)

    def view(argv: list[str]) -> int:
        from motionprior.cli import view_cmd

        return view_cmd.main(argv)

    def compare(argv: list[str]) -> int:
        from motionprior.cli import compare_cmd

        return compare_cmd.main(argv)

    def render(argv: list[str]) -> int:
        from motionprior.cli import render_cmd

        return render_cmd.main(argv)

    def serve(argv: list[str]) -> int:
        from motionprior.cli import serve_cmd

        return serve_cmd.main(argv)

    def plot(argv: list[str]) -> int:
        from motionprior.cli import plot_cmd

        return plot_cmd.main(argv)

    return {
        "demo": ("load the built-in walk, play it on the character, print pose errors", demo),
        "motion": ("list, inspect, convert and export motion clips", motion),
        "data": ("build and summarise training datasets from manifests", data),
        "pose-error": ("pose error between two motions (time-aligned or DTW)", pose_error),
        "train": ("train a policy (PPO + AMP / tracking)", train),
        "eval": ("evaluate a trained policy", evaluate),
        "export": ("a trained policy's actor as ONNX (inference without torch)", export),
        "compare": ("train and evaluate variants x seeds under one budget; report", compare),
        "bench": ("benchmarks: env, train", bench),
        "view": ("play a clip in MuJoCo's interactive viewer", view),
        "render": ("video (mp4/gif) of a clip or a policy with its reference ghost", render),
        "serve": ("browser viewer of a clip, a dataset or a policy rollout", serve),
        "plot": ("PNG learning curves of one or several runs", plot),
    }


def main(argv: list[str] | None = None) -> int:
    # Torch's OpenMP threads spin for a while after each parallel region by default, on the
    # cores MuJoCo's thread pool steps the worlds on: on 2 cores that slowed a training
    # iteration's physics by about a fifth (`bench train --profile`, results/efficiency).
    # Sleeping instead changes no number, only who waits. Read once, when torch loads
    # (lazily, below); a policy the user set stands.
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    argv = list(sys.argv[1:] if argv is None else argv)
    commands = _commands()
    if not argv or argv[0] in ("-h", "--help"):
        print("usage: motionprior COMMAND [ARGS]\n\ncommands:")
        for name, (help_text, _) in commands.items():
            print(f"  {name:<12} {help_text}")
        return 0
    name, rest = argv[0], argv[1:]
    if name not in commands:
        print(f"motionprior: unknown command {name!r} (see motionprior --help)", file=sys.stderr)
        return 2
    try:
        return commands[name][1](rest)
    except InputFileError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
