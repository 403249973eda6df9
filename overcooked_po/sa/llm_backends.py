"""Chat backends for the LLM answerer: any OpenAI-compatible server, and a response cache.

:class:`OpenAIChat` talks to OpenAI, vLLM, llama.cpp's server, Ollama or any other server that
speaks the OpenAI chat-completions protocol, through the official ``openai`` client (the ``llm``
extra). :class:`ResponseCache` stores every reply in SQLite, keyed by the model, its settings and
the exact messages, so a sweep is never paid for twice and a finished evaluation replays offline.

Settings come from the arguments, else from the environment: ``OPENAI_BASE_URL`` (default
``https://api.openai.com/v1``), ``OPENAI_API_KEY`` and ``OVERCOOKED_PO_LLM_MODEL``.
"""

from __future__ import annotations

import hashlib
import json
import os
import sqlite3
import threading
import time
from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any, NamedTuple
from urllib.parse import urlparse

from ..core.errors import OvercookedPOError

Messages = Sequence[Mapping[str, str]]

DEFAULT_BASE_URL = "https://api.openai.com/v1"
#: Hosts that always need an API key.
HOSTED_NEEDING_KEY = ("api.openai.com",)
#: What the client sends as a key to a local server that needs none.
PLACEHOLDER_KEY = "not-needed"


class LLMError(OvercookedPOError):
    """The language-model server cannot be used: unreachable, unknown model, refused key, or no
    reply after the retries."""


class LLMCacheMiss(LLMError):
    """A prompt that a cache-only run found no stored reply for."""


class Completion(NamedTuple):
    """One reply: its ``text``, the token counts the server reported (0 when it reports
    none), the request's wall-clock ``latency_s`` in seconds, retries included (the original
    request's for a cached reply), and whether it came from the cache."""

    text: str
    prompt_tokens: int
    completion_tokens: int
    latency_s: float
    cached: bool = False


def _openai() -> Any:
    try:
        import openai
    except ImportError:
        raise LLMError(
            "the LLM answerer needs the openai client: pip install 'overcooked_po[llm]'"
        ) from None
    return openai


class OpenAIChat:
    """Chat completions from an OpenAI-compatible server.

    ``model``, ``base_url`` and ``api_key`` default to ``OVERCOOKED_PO_LLM_MODEL``,
    ``OPENAI_BASE_URL`` and ``OPENAI_API_KEY``. ``timeout_s`` bounds each request in seconds;
    rate limits (429), server errors (5xx), timeouts and dropped connections are retried up
    to ``max_retries`` times with exponential backoff (the client's own, which honours a
    server's ``Retry-After``). ``concurrency`` caps the requests in flight in
    :meth:`complete_many`. ``temperature`` and ``max_tokens`` (None: the server's default)
    are sent with every request and are part of the cache key.

    Constructing one contacts no server; call :meth:`check` before a sweep.
    """

    def __init__(
        self,
        model: str | None = None,
        base_url: str | None = None,
        api_key: str | None = None,
        timeout_s: float = 30,
        max_retries: int = 4,
        concurrency: int = 4,
        temperature: float = 0,
        max_tokens: int | None = None,
    ) -> None:
        model = model or os.environ.get("OVERCOOKED_PO_LLM_MODEL")
        if not model:
            raise LLMError(
                "no model named: pass model=... (evaluate.py --llm-model) or set "
                "OVERCOOKED_PO_LLM_MODEL"
            )
        if timeout_s <= 0 or max_retries < 0 or concurrency < 1:
            raise LLMError(
                f"timeout_s={timeout_s!r}, max_retries={max_retries!r}, "
                f"concurrency={concurrency!r}: need timeout_s > 0, max_retries >= 0, "
                "concurrency >= 1"
            )
        self.model = model
        self.base_url = (base_url or os.environ.get("OPENAI_BASE_URL") or DEFAULT_BASE_URL)
        self.base_url = self.base_url.rstrip("/")
        self.api_key = api_key or os.environ.get("OPENAI_API_KEY") or None
        self.timeout_s = float(timeout_s)
        self.max_retries = int(max_retries)
        self.concurrency = int(concurrency)
        self.temperature = temperature
        self.max_tokens = max_tokens
        self._client = _openai().OpenAI(
            base_url=self.base_url,
            api_key=self.api_key or PLACEHOLDER_KEY,
            timeout=self.timeout_s,
            max_retries=self.max_retries,
        )

    @property
    def settings(self) -> dict[str, Any]:
        """The sampling settings sent with each request (part of the cache key)."""
        return {"temperature": self.temperature, "max_tokens": self.max_tokens}

    @property
    def needs_key(self) -> bool:
        """Whether ``base_url`` is a hosted endpoint that refuses requests without a key."""
        return urlparse(self.base_url).hostname in HOSTED_NEEDING_KEY

    def __repr__(self) -> str:
        return f"OpenAIChat(model={self.model!r}, base_url={self.base_url!r})"

    def check(self) -> list[str]:
        """Fail fast, before a sweep, when this backend cannot work; return the served models.

        Raises :class:`LLMError` when a hosted endpoint has no key, no server answers at
        ``base_url``, the server refuses the key, or it does not serve ``model`` (the error
        lists the models it does serve). A server without ``/v1/models`` is probed with a
        one-token completion instead (and an empty list is returned). No retries: a few
        seconds at most.
        """
        if self.needs_key and not self.api_key:
            raise LLMError(
                f"{self.base_url} needs an API key: set OPENAI_API_KEY or pass api_key=... "
                "(for a local server set OPENAI_BASE_URL, e.g. http://localhost:11434/v1)"
            )
        openai = _openai()
        client = self._client.with_options(max_retries=0, timeout=min(self.timeout_s, 10.0))
        try:
            served = sorted(m.id for m in client.models.list())
        except openai.NotFoundError:
            served = None
        except openai.APIError as e:
            raise self._error(e) from None
        if served is not None:
            if self.model not in served and f"{self.model}:latest" not in served:
                raise LLMError(
                    f"model {self.model!r} is not served at {self.base_url}; served: {served}"
                )
            return served
        try:
            client.chat.completions.create(
                model=self.model, messages=[{"role": "user", "content": "Say OK."}], max_tokens=1
            )
        except openai.APIError as e:
            raise self._error(e) from None
        return []

    @property
    def _tries(self) -> str:
        n = self.max_retries + 1
        return f"{n} tr{'y' if n == 1 else 'ies'}"

    def _error(self, e: Exception) -> LLMError:
        """A clear :class:`LLMError` for a failed request."""
        openai = _openai()
        where = f"{self.model!r} at {self.base_url}"
        if isinstance(e, openai.APITimeoutError):
            return LLMError(
                f"no reply from {where} within {self.timeout_s:g} s, {self._tries}; raise "
                "timeout_s or check the server's load"
            )
        if isinstance(e, openai.APIConnectionError):
            return LLMError(
                f"no server reachable at {self.base_url} ({e}); start it (e.g. `ollama serve`, "
                "`vllm serve MODEL`, `llama-server -m MODEL.gguf`) or set OPENAI_BASE_URL"
            )
        if isinstance(e, (openai.AuthenticationError, openai.PermissionDeniedError)):
            return LLMError(
                f"{self.base_url} refused the API key ({e.status_code}); set OPENAI_API_KEY or "
                "pass api_key=..."
            )
        if isinstance(e, openai.NotFoundError):
            return LLMError(f"model {self.model!r} not found at {self.base_url}: {e.message}")
        if isinstance(e, openai.APIStatusError):
            retried = e.status_code in (408, 409, 429) or e.status_code >= 500
            return LLMError(
                f"{where} answered HTTP {e.status_code}"
                f"{f' after {self._tries}' if retried else ''}: {e.message}"
            )
        return LLMError(f"bad reply from {where}: {e}")

    def complete(self, messages: Messages) -> Completion:
        """One chat completion (retried as the class docstring says); :class:`LLMError` when
        it fails for good."""
        openai = _openai()
        kwargs: dict[str, Any] = {"temperature": self.temperature}
        if self.max_tokens is not None:
            kwargs["max_tokens"] = self.max_tokens
        start = time.perf_counter()
        try:
            reply = self._client.chat.completions.create(
                model=self.model, messages=[dict(m) for m in messages], **kwargs
            )
            text = reply.choices[0].message.content or ""
        except openai.APIError as e:
            raise self._error(e) from None
        except (AttributeError, IndexError, TypeError, ValueError) as e:
            raise LLMError(f"malformed reply from {self.model!r} at {self.base_url}: {e}") from None
        latency = time.perf_counter() - start
        usage = reply.usage
        return Completion(
            text,
            int(getattr(usage, "prompt_tokens", 0) or 0),
            int(getattr(usage, "completion_tokens", 0) or 0),
            latency,
        )

    def complete_many(self, batch: Sequence[Messages]) -> list[Completion]:
        """Completions for many prompts, in order, with at most ``concurrency`` in flight.
        The first request that fails for good raises :class:`LLMError` and cancels the
        requests not yet sent."""
        if len(batch) <= 1 or self.concurrency == 1:
            return [self.complete(m) for m in batch]
        with ThreadPoolExecutor(max_workers=min(self.concurrency, len(batch))) as pool:
            futures = [pool.submit(self.complete, m) for m in batch]
            try:
                return [f.result() for f in futures]
            except BaseException:
                pool.shutdown(cancel_futures=True)  # one failure: send no more
                raise


class ResponseCache:
    """Stored replies in an SQLite file, keyed by :meth:`key` (model, settings, messages).

    With ``cache_only`` the answerer never sends a request: a prompt with no stored reply
    raises :class:`LLMCacheMiss`. Safe to share between threads; usable as a context manager.
    """

    def __init__(self, path: str | os.PathLike[str], cache_only: bool = False) -> None:
        self.path = Path(path)
        self.cache_only = cache_only
        if cache_only and not self.path.is_file():
            raise LLMCacheMiss(
                f"cache-only mode needs an existing cache file; {str(self.path)!r} does not exist"
            )
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._lock = threading.Lock()
        try:
            self._db = sqlite3.connect(self.path, check_same_thread=False)
            self._db.execute(
                "CREATE TABLE IF NOT EXISTS replies (key TEXT PRIMARY KEY, model TEXT, "
                "request TEXT, text TEXT, prompt_tokens INTEGER, completion_tokens INTEGER, "
                "latency_s REAL, created REAL)"
            )
            self._db.commit()
        except sqlite3.DatabaseError as e:
            raise LLMError(f"{str(self.path)!r} is not a usable response cache: {e}") from None

    @staticmethod
    def key(model: str, settings: Mapping[str, Any], messages: Messages) -> str:
        """The sha256 hex digest of the model, its settings and the messages."""
        blob = json.dumps(
            {"model": model, "settings": dict(settings), "messages": [dict(m) for m in messages]},
            sort_keys=True,
            separators=(",", ":"),
            ensure_ascii=False,
        )
        return hashlib.sha256(blob.encode()).hexdigest()

    def get(self, key: str) -> Completion | None:
        """The stored reply for ``key`` (marked ``cached``), or None."""
        with self._lock:
            row = self._db.execute(
                "SELECT text, prompt_tokens, completion_tokens, latency_s FROM replies "
                "WHERE key = ?",
                (key,),
            ).fetchone()
        return None if row is None else Completion(*row, cached=True)

    def put_many(
        self, entries: Sequence[tuple[str, str, Messages, Completion]]
    ) -> None:
        """Store ``(key, model, messages, completion)`` entries in one transaction."""
        rows = [
            (key, model, json.dumps([dict(m) for m in messages], ensure_ascii=False), c.text,
             c.prompt_tokens, c.completion_tokens, c.latency_s, time.time())
            for key, model, messages, c in entries
        ]
        with self._lock, self._db:
            self._db.executemany("INSERT OR REPLACE INTO replies VALUES (?,?,?,?,?,?,?,?)", rows)

    def __len__(self) -> int:
        with self._lock:
            return self._db.execute("SELECT COUNT(*) FROM replies").fetchone()[0]

    def close(self) -> None:
        """Close the file."""
        with self._lock:
            self._db.close()

    def __enter__(self) -> ResponseCache:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"ResponseCache({str(self.path)!r}, cache_only={self.cache_only})"
