<!DOCTYPE html>
<html><head><title>robot</title></head><body><p>moved</p></body></html>
