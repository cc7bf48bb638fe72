"""A throwaway PostgreSQL server on a free loopback port, for the tests and the benchmarks.

The server's files live in a new directory under the system temporary directory, removed
when it stops. PostgreSQL refuses to run as root: as root the server runs as the
``postgres`` user (``runuser``), so that directory is given to that user and every command
runs from it (the caller's directory may be one that user cannot read). It listens on
127.0.0.1 only, its Unix socket in its own directory, and asks for a password
(scram-sha-256), as a real database server would.

    python tools/postgres_server.py     # start one, print its sihd_tune URL; Ctrl-C stops it
"""

from __future__ import annotations

import os
from pathlib import Path
import pwd
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
from typing import Optional, Sequence

#: Where Debian and Ubuntu install the server binaries (one directory per major version).
DEBIAN_BINARIES = Path('/usr/lib/postgresql')
#: The server's user when started as root.
SERVER_USER = 'postgres'
#: Durability is not wanted of a throwaway database; speed is.
SETTINGS = ('fsync=off', 'synchronous_commit=off', 'full_page_writes=off')


class Unavailable(RuntimeError):
    """No PostgreSQL server can be started here (the message says why)."""


def find_binaries() -> Path:
    """Return the directory of ``initdb`` and ``pg_ctl``: the newest Debian one, else PATH."""
    found = sorted((d for d in DEBIAN_BINARIES.glob('*/bin') if (d / 'pg_ctl').exists()),
                   key=lambda d: int(d.parent.name) if d.parent.name.isdigit() else 0)
    if found:
        return found[-1]
    on_path = shutil.which('pg_ctl')
    if on_path and (Path(on_path).parent / 'initdb').exists():
        return Path(on_path).parent
    raise Unavailable(f'no PostgreSQL server binaries (initdb, pg_ctl) in {DEBIAN_BINARIES}/*/bin '
                      'or on PATH')


def free_port() -> int:
    """Return a TCP port of 127.0.0.1 that nothing listens on now."""
    with socket.socket() as probe:
        probe.bind(('127.0.0.1', 0))
        return probe.getsockname()[1]


def _reachable(path: Path) -> bool:
    """Whether any user can traverse ``path`` and its parents."""
    return all(p.stat().st_mode & 0o001 for p in (path, *path.parents))


class PostgresServer:
    """Start with ``with PostgresServer() as server:``; ``server.url`` is sihd_tune's URL.

    Attributes:
        database: The empty database created for the caller.
        user, password: The role that owns it (password authentication over TCP).
    """

    def __init__(self, database: str = 'sihd', user: str = 'sihd') -> None:
        """Choose the names; nothing starts before :meth:`start`."""
        self.database, self.user = database, user
        self.password = secrets.token_hex(8)
        self.port: Optional[int] = None
        self.root: Optional[Path] = None
        self.binaries = find_binaries()
        self._as_user: list[str] = []
        if os.geteuid() == 0:
            if shutil.which('runuser') is None:
                raise Unavailable('running as root, and no runuser to start PostgreSQL as '
                                  f'{SERVER_USER}')
            try:
                self._owner = pwd.getpwnam(SERVER_USER)
            except KeyError:
                raise Unavailable(f'running as root, and no {SERVER_USER} user to start '
                                  'PostgreSQL as') from None
            self._as_user = ['runuser', '-u', SERVER_USER, '--']

    @property
    def url(self) -> str:
        """The storage URL of the database, in docs/tuning.md's form."""
        return (f'postgresql+psycopg://{self.user}:{self.password}@127.0.0.1:{self.port}/'
                f'{self.database}')

    def _run(self, program: str, *arguments: str) -> None:
        """Run a server program as the server's user, from its directory."""
        command = [*self._as_user, str(self.binaries / program), *arguments]
        result = subprocess.run(command, cwd=self.root, capture_output=True, text=True,
                                env={**os.environ, 'PGPASSWORD': self.password}, timeout=120)
        if result.returncode != 0:
            log = self.root / 'server.log'
            tail = log.read_text()[-2000:] if log.exists() else ''
            raise RuntimeError(f'{program} failed ({result.returncode}): '
                               f'{result.stderr.strip()}\n{tail}')

    def start(self) -> PostgresServer:
        """Create the cluster, start the server, create the database."""
        base = next((Path(d) for d in (tempfile.gettempdir(), '/tmp') if _reachable(Path(d))),
                    None)
        if self._as_user and base is None:
            raise Unavailable(f'no temporary directory that {SERVER_USER} can reach')
        self.root = Path(tempfile.mkdtemp(prefix='sihd_pg.', dir=base))
        try:
            (self.root / 'password').write_text(self.password + '\n')
            if self._as_user:
                for path in (self.root, self.root / 'password'):
                    os.chown(path, self._owner.pw_uid, self._owner.pw_gid)
            self._run('initdb', '--pgdata', 'data', '--username', self.user,
                      '--pwfile', 'password', '--auth-local', 'trust',
                      '--auth-host', 'scram-sha-256', '--encoding', 'UTF8', '--no-sync')
            for attempt in range(3):  # another process may take the port meanwhile
                self.port = free_port()
                options = ' '.join([f'-c listen_addresses=127.0.0.1 -p {self.port}',
                                    f'-k {self.root}'] + [f'-c {s}' for s in SETTINGS])
                try:
                    self._run('pg_ctl', 'start', '--pgdata', 'data', '--wait', '--timeout',
                              '60', '--log', 'server.log', '-o', options)
                    break
                except RuntimeError:
                    if attempt == 2:
                        raise
            self._run('createdb', '--host', '127.0.0.1', '--port', str(self.port),
                      '--username', self.user, self.database)
        except BaseException:
            self.stop()
            raise
        return self

    def stop(self) -> None:
        """Stop the server (if it runs) and remove its directory."""
        if self.root is None:
            return
        if (self.root / 'data' / 'postmaster.pid').exists():
            self._run('pg_ctl', 'stop', '--pgdata', 'data', '--mode', 'fast', '--wait')
        shutil.rmtree(self.root, ignore_errors=True)
        self.root = None

    def __enter__(self) -> PostgresServer:
        """Start the server."""
        return self.start()

    def __exit__(self, *exc) -> None:
        """Stop the server and remove its files."""
        self.stop()


def _interrupt(signum, frame) -> None:
    raise KeyboardInterrupt


def main(argv: Sequence[str]) -> int:
    """Start a server and keep it until Ctrl-C or SIGTERM."""
    del argv
    # Also when started in the background, where a shell leaves SIGINT ignored.
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, _interrupt)
    try:
        with PostgresServer() as server:
            print(f'PostgreSQL {server.binaries.parent.name} on 127.0.0.1:{server.port}; '
                  f'--storage {server.url}\nCtrl-C stops it and removes {server.root}',
                  flush=True)
            try:
                signal.pause()
            except KeyboardInterrupt:
                pass
    except Unavailable as error:
        print(f'postgres_server: {error}', file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
