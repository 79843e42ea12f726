/* src/cli/myoshare.c */
int main(void)
{
    return 0;
}
