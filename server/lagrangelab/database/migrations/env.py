"""Alembic's environment: migrate the connection :func:`lagrangelab.database.migrate`
hands over (``config.attributes["connection"]``), inside its transaction and its lock.

Run by Alembic, never imported by the app. Without a connection (Alembic's own command
line) it opens ``$LAGRANGELAB_DATABASE_URL``, or the default SQLite file.
"""

from __future__ import annotations

from alembic import context

from lagrangelab.database import _engine, default_database_url, engine_url

connection = context.config.attributes.get("connection")
if connection is None:
    engine = _engine(engine_url(default_database_url()))
    with engine.connect() as connection:
        context.configure(connection=connection, render_as_batch=True)
        with context.begin_transaction():
            context.run_migrations()
    engine.dispose()
else:
    # render_as_batch: SQLite cannot ALTER most things; batch mode copies the table instead
    context.configure(connection=connection, render_as_batch=True)
    with context.begin_transaction():
        context.run_migrations()
