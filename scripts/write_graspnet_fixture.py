"""Write a tiny, valid GraspNet-1B tree: `python scripts/write_graspnet_fixture.py ROOT [--seed S]`.

The writer is simgrasp.graspnet.fixture.write_fixture (the tests import it from there); its
docstring lists what is written. Then try:

    simgrasp graspnet ROOT --scene 0 --ann 0 --camera kinect --out g.npy
    simgrasp pairs --graspnet ROOT --scene 0 --ann 0 --camera kinect --object 5 --out o.h5
"""

from __future__ import annotations

import argparse

from simgrasp.graspnet.fixture import write_fixture


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("root", help="directory to write the tree into (created if needed)")
    parser.add_argument("--seed", type=int, default=0, help="seeds the labels (deterministic)")
    args = parser.parse_args()
    info = write_fixture(args.root, seed=args.seed)
    print(f"wrote a GraspNet-1B fixture under {info.root}: scene {info.scene}, objects {list(info.object_ids)} "
          f"(list order), frames {list(info.anns)}, cameras {list(info.cameras)}")


if __name__ == "__main__":
    main()
