/* startup.c: the one routine impgen.firmware adds to every firmware image.
 *
 * The emulator calls a function with its return address (LR) set to impgen_halt and
 * stops when the core reaches it, so its body never runs there; on a board it parks the
 * core. No vector table: the emulator starts at the function it calls. */

void impgen_halt(void);

void impgen_halt(void)
{
    for (;;) {
    }
}
