"""OpenCV FileStorage YAML/XML parsing (private helper of :mod:`.calibration`).

OpenCV's YAML starts with ``%YAML:1.0`` (not a directive PyYAML accepts) and tags matrices
``!!opencv-matrix`` (``rows``, ``cols``, ``dt``, ``data``); its XML marks them with
``type_id="opencv-matrix"`` and writes sequences as space-separated text or ``<_>`` items.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import numpy as np

from fvvgraph.errors import input_error

__all__: list[str] = []  # private


def read_filestorage(path: Path) -> dict[str, Any]:
    """The top-level mapping of an OpenCV FileStorage file (matrices as ndarrays)."""
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise input_error(path, f"cannot read as UTF-8 text ({exc})") from exc
    try:
        if path.suffix.lower() == ".xml":
            return _parse_xml(path, text)
        return _parse_yaml(path, text)
    except RecursionError:  # both parsers follow nesting by recursion
        raise input_error(path, "nested too deeply to be a calibration") from None


def _parse_yaml(path: Path, text: str) -> dict[str, Any]:
    import yaml

    class _Loader(yaml.SafeLoader):
        """SafeLoader that builds ndarrays from OpenCV's ``!!opencv-matrix`` nodes."""

    def _matrix(loader: yaml.SafeLoader, node: yaml.Node) -> np.ndarray:
        fields = loader.construct_mapping(node, deep=True)
        try:
            data = np.asarray(fields["data"], dtype=np.float64).reshape(-1)
            shape = (
                tuple(int(n) for n in fields["sizes"]) if "sizes" in fields
                else (int(fields["rows"]), int(fields["cols"]))
            )
            return data.reshape(shape)
        except (KeyError, TypeError, ValueError) as exc:
            line = node.start_mark.line + 1
            raise input_error(
                path, f"line {line}: an opencv-matrix needs rows, cols and rows*cols data ({exc})"
            ) from exc

    for tag in ("opencv-matrix", "opencv-nd-matrix"):
        _Loader.add_constructor(f"tag:yaml.org,2002:{tag}", _matrix)
    # OpenCV writes "%YAML:1.0", which is not a YAML directive PyYAML can scan: blank it
    # (keeping the line, so that line numbers in messages stay right)
    text = re.sub(r"\A\ufeff?%YAML:?\s*1\.\d+[^\n]*", "", text)
    try:
        document = yaml.load(text, Loader=_Loader)  # a SafeLoader subclass: no arbitrary objects
    except yaml.YAMLError as exc:
        raise input_error(path, f"not valid OpenCV YAML ({exc})".replace("\n", " ")) from exc
    if not isinstance(document, dict):
        raise input_error(path, f"expected a mapping of fields, got {type(document).__name__}")
    return document


def _parse_xml(path: Path, text: str) -> dict[str, Any]:
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise input_error(path, f"not valid XML ({exc})") from exc
    if root.tag != "opencv_storage":
        raise input_error(path, f"expected an <opencv_storage> root element, got <{root.tag}>")
    return {child.tag: _xml_value(path, child) for child in root}


def _xml_value(path: Path, element: ET.Element) -> Any:
    if element.get("type_id") in ("opencv-matrix", "opencv-nd-matrix"):
        fields = {child.tag: (child.text or "").split() for child in element}
        try:
            data = np.asarray(fields["data"], dtype=np.float64)
            shape = (
                tuple(int(n) for n in fields["sizes"]) if "sizes" in fields
                else (int(fields["rows"][0]), int(fields["cols"][0]))
            )
            return data.reshape(shape)
        except (KeyError, IndexError, ValueError) as exc:
            raise input_error(
                path, "an opencv-matrix needs rows, cols and rows*cols data",
                field=f"<{element.tag}>",
            ) from exc
    children = list(element)
    if children:
        if all(child.tag == "_" for child in children):
            return [_xml_value(path, child) for child in children]
        return {child.tag: _xml_value(path, child) for child in children}
    tokens = re.findall(r'"([^"]*)"|(\S+)', element.text or "")
    values = [_xml_scalar(quoted, bare) for quoted, bare in tokens]
    if len(values) == 1:
        return values[0]
    return values


def _xml_scalar(quoted: str, bare: str) -> Any:
    if not bare:
        return quoted
    for kind in (int, float):
        try:
            return kind(bare)
        except ValueError:
            pass
    return bare
