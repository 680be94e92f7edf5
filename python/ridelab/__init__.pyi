from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence

import numpy as np

MODEL_VERSION: str
MODES: tuple

class ScenarioError(ValueError):
    errors: List[Dict[str, str]]
    def __init__(self, message: str, errors: List[Dict[str, str]]) -> None: ...

class RunError(RuntimeError): ...

class Report:
    json: Dict[str, Any]
    series: Dict[str, Dict[str, np.ndarray]]
    @property
    def model_version(self) -> str: ...
    @property
    def scenario(self) -> Dict[str, Any]: ...
    @property
    def units(self) -> Dict[str, str]: ...
    @property
    def metrics(self) -> Dict[str, Dict[str, float]]: ...
    @property
    def reductions(self) -> Dict[str, Dict[str, float]]: ...

def run(
    scenario: Optional[Mapping[str, Any]] = None,
    *,
    preset: Optional[str] = None,
    modes: Iterable[str] = ...,
    set: Optional[Mapping[str, Any]] = None,
    series: bool = True,
) -> Report: ...
def expand(
    variants: Optional[Sequence[Mapping[str, Any]]] = None, sweep: Optional[Sequence[Mapping[str, Any]]] = None
) -> List[Dict[str, Any]]: ...
def batch(
    variants: Optional[Sequence[Mapping[str, Any]]] = None,
    modes: Iterable[str] = ...,
    workers: Optional[int] = None,
    *,
    sweep: Optional[Sequence[Mapping[str, Any]]] = None,
    scenario: Optional[Mapping[str, Any]] = None,
    preset: Optional[str] = None,
    set: Optional[Mapping[str, Any]] = None,
) -> List[Dict[str, Any]]: ...
def robust(
    spec: Mapping[str, Any],
    *,
    scenario: Optional[Mapping[str, Any]] = None,
    preset: Optional[str] = None,
    set: Optional[Mapping[str, Any]] = None,
    workers: Optional[int] = None,
) -> Dict[str, Any]: ...
def tune(spec: Mapping[str, Any], *, workers: Optional[int] = None) -> Dict[str, Any]: ...
def presets() -> List[Dict[str, str]]: ...
def tunables() -> List[Dict[str, Any]]: ...
def modes() -> List[Dict[str, Any]]: ...
def metrics() -> List[Dict[str, Any]]: ...
