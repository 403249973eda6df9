"""Draw every built-in kitchen at its start state into docs/gallery/ and print the Markdown.

    python scripts/layout_gallery.py
"""

from __future__ import annotations

from pathlib import Path

from overcooked_po import layouts
from overcooked_po.render import draw_world, save_png

OUT = Path(__file__).resolve().parent.parent / "docs" / "gallery"


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    rows = ["| layout | size | players | start | picture |", "|---|---|---|---|---|"]
    for name in layouts.names():
        layout = layouts.load(name)
        state = layout.initial_state()
        save_png(OUT / f"{name}.png", draw_world(layout, state, tile=24))
        what = layout.description or "Overcooked-AI classic"
        alias = f" (`{layout.aliases[0]}`)" if layout.aliases else ""
        rows.append(
            f"| `{name}`{alias}: {what} | {layout.width}x{layout.height} | {layout.n_players} "
            f"| {len(layout.start_items)} items, horizon {layout.horizon} "
            f"| ![{name}](docs/gallery/{name}.png) |"
        )
    print("\n".join(rows))


if __name__ == "__main__":
    main()
