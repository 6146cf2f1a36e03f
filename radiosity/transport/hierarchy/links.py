"""Links as growable arrays, no Python object per link.

A `LinkStore` holds links of one kind: int32 receiver node, int32 source node, float32 form
factor (unoccluded; ``width`` of them per link: 1 for a leaf or planar receiver, 6 for a cluster
receiver's half-axis channels) and uint8 visibility (0..255 for 0..1, `VIS_SCALE`). The arrays
grow by doubling (at most twice the links' bytes are held), links are removed by a mask.

`Links` is the set of stores: straight links to leaf/planar receivers and to clusters, and the
same two for every specular path (a link by way of a mirror or a pane carries its specular
weight in its factor, `radiosity.transport.hierarchy.specular`).
"""

from __future__ import annotations

import numpy as np

#: visibility is stored as round(VIS_SCALE * v), v in [0, 1]
VIS_SCALE = 255
#: bytes of one link with one factor (receiver, source, factor, visibility)
LINK_BYTES = 4 + 4 + 4 + 1


class LinkStore:
    """Links of one kind (see the module docstring); ``via`` names the specular path (-1: none)."""

    def __init__(self, width: int = 1, via: int = -1, capacity: int = 1024):
        self.width, self.via = int(width), int(via)
        self.n = 0
        self._recv = np.empty(capacity, np.int32)
        self._src = np.empty(capacity, np.int32)
        self._ff = np.empty((capacity, self.width), np.float32)
        self._vis = np.empty(capacity, np.uint8)

    def __len__(self) -> int:
        return self.n

    @property
    def recv(self) -> np.ndarray:
        return self._recv[:self.n]

    @property
    def src(self) -> np.ndarray:
        return self._src[:self.n]

    @property
    def ff(self) -> np.ndarray:
        """(n, width) float32 unoccluded factors."""
        return self._ff[:self.n]

    @property
    def vis(self) -> np.ndarray:
        return self._vis[:self.n]

    @property
    def visibility(self) -> np.ndarray:
        """(n,) float32 in [0, 1]."""
        return self.vis.astype(np.float32) / VIS_SCALE

    @property
    def nbytes(self) -> int:
        """Bytes allocated (capacity, not only the links held)."""
        return int(self._recv.nbytes + self._src.nbytes + self._ff.nbytes + self._vis.nbytes)

    def append(self, recv, src, ff, vis) -> None:
        """Add links: recv, src (k,) node numbers, ff (k, width) factors, vis (k,) in [0, 1]."""
        k = len(recv)
        if k == 0:
            return
        need = self.n + k
        if need > len(self._recv):
            cap = max(need, 2 * len(self._recv))
            for name in ("_recv", "_src", "_ff", "_vis"):
                old = getattr(self, name)
                new = np.empty((cap,) + old.shape[1:], old.dtype)
                new[:self.n] = old[:self.n]
                setattr(self, name, new)
        s = slice(self.n, need)
        self._recv[s] = recv
        self._src[s] = src
        self._ff[s] = np.asarray(ff, dtype=np.float32).reshape(k, self.width)
        self._vis[s] = np.clip(np.rint(np.asarray(vis) * VIS_SCALE), 0, VIS_SCALE).astype(np.uint8)
        self.n = need

    def remove(self, mask: np.ndarray) -> None:
        """Drop the links where ``mask`` (n,) is True, keeping the others' order."""
        keep = ~np.asarray(mask, dtype=bool)
        k = int(keep.sum())
        for name in ("_recv", "_src", "_ff", "_vis"):
            arr = getattr(self, name)
            arr[:k] = arr[:self.n][keep]
        self.n = k


class Links:
    """The link stores of a hierarchy, by (specular path, receiver width)."""

    def __init__(self):
        self.stores: dict[tuple[int, int], LinkStore] = {}

    def store(self, via: int, width: int) -> LinkStore:
        key = (int(via), int(width))
        if key not in self.stores:
            self.stores[key] = LinkStore(width=width, via=via)
        return self.stores[key]

    def __iter__(self):
        return iter(self.stores.values())

    def __len__(self) -> int:
        return sum(len(s) for s in self.stores.values())

    @property
    def nbytes(self) -> int:
        return sum(s.nbytes for s in self.stores.values())
